//! The durable store: an embedded SQLite file (WAL mode).
//!
//! Jobs and studies are JSON text columns (so new fields round-trip without
//! schema changes) beside indexed `status` / `finished_at` / `terrain`
//! columns; a job's result is a column of its own so listings never read
//! it. Uploaded terrains keep their heights as a little-endian `f32` blob
//! and are also held in memory (they are immutable and every submission
//! reads one). Built-in terrains keep only their id and place in the
//! listing: their heights come from the code at every start.
//!
//! Durability: `journal_mode=WAL` with `synchronous=FULL`, so a commit
//! (a job accepted before its 202, every state change) survives a killed
//! process *and* a power loss or kernel crash; NORMAL would survive the
//! first only. Writes happen on state changes (a handful per job), so the
//! fsync per commit costs little. One writer connection (behind a mutex)
//! and one reader connection: WAL lets reads proceed while a write commits.

use super::collection::Collection;
use super::{
    parse_id, DeleteError, JobRecipe, KeyRecord, KeyScope, PendingWebhook, Retention, Store,
    StoreError, StoreResult, StudyRecipe, JOB_PREFIX, STUDY_PREFIX, TERRAIN_PREFIX,
};
use crate::jobs::model::{Job, JobStatus, Page, RunInfo, Study, TerrainRecord};
use crate::planning::plan::PlanResult;
use crate::terrain::Terrain;
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, Transaction};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, RwLock};
use std::time::Duration;

/// The schema this code writes (`PRAGMA user_version`).
pub const SCHEMA_VERSION: i64 = 2;

/// Each step takes the schema from version `i` to `i + 1`.
const MIGRATIONS: &[&str] = &[
    // 0 → 1: the first schema.
    "CREATE TABLE sequences (name TEXT PRIMARY KEY, next INTEGER NOT NULL);
     INSERT INTO sequences VALUES ('jobs', 1), ('studies', 1), ('terrains', 1);
     CREATE TABLE jobs (
         seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, status TEXT NOT NULL,
         terrain TEXT NOT NULL, finished_at TEXT,
         record TEXT NOT NULL, result TEXT, recipe TEXT NOT NULL);
     CREATE INDEX jobs_by_status ON jobs (status, seq);
     CREATE INDEX jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
     CREATE TABLE studies (
         seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, status TEXT NOT NULL,
         terrain TEXT NOT NULL, finished_at TEXT,
         record TEXT NOT NULL, recipe TEXT NOT NULL);
     CREATE INDEX studies_by_status ON studies (status, seq);
     CREATE TABLE terrains (
         seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, builtin INTEGER NOT NULL,
         created_at TEXT NOT NULL, meta TEXT NOT NULL, heights BLOB);
     CREATE TABLE idempotency_keys (
         scope TEXT NOT NULL, key TEXT NOT NULL, fingerprint TEXT NOT NULL,
         resource TEXT NOT NULL, created_at TEXT NOT NULL,
         PRIMARY KEY (scope, key));
     CREATE INDEX keys_by_age ON idempotency_keys (created_at);",
    // 1 → 2: the webhook outbox (deliveries survive a restart).
    "CREATE TABLE webhooks (
         seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE,
         url TEXT NOT NULL, event TEXT NOT NULL, body BLOB NOT NULL,
         created_at TEXT NOT NULL);",
];

/// A terrain's grid parameters (the heights are a blob beside them).
#[derive(Serialize, Deserialize)]
struct TerrainMeta {
    name: String,
    cols: usize,
    rows: usize,
    cell_size: f64,
    origin: (f64, f64),
    filled_cells: usize,
    /// Its coordinate reference system, if it has one (absent in rows
    /// written before geo-referencing existed).
    #[serde(default)]
    geo: Option<crate::geo::GeoFrame>,
}

pub struct SqliteStore {
    path: PathBuf,
    writer: Mutex<Connection>,
    reader: Mutex<Connection>,
    /// Every terrain, by sequence number (built-ins once registered).
    terrains: RwLock<Collection<TerrainRecord>>,
    /// Held while the store is open: one server per file.
    _lock: super::lock::WriterLock,
}

impl std::fmt::Debug for SqliteStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqliteStore")
            .field("path", &self.path)
            .finish()
    }
}

fn db_error(e: rusqlite::Error) -> StoreError {
    use rusqlite::ErrorCode;
    let transient = match &e {
        rusqlite::Error::SqliteFailure(f, _) => matches!(
            f.code,
            ErrorCode::DatabaseBusy
                | ErrorCode::DatabaseLocked
                | ErrorCode::DiskFull
                | ErrorCode::SystemIoFailure
                | ErrorCode::CannotOpen
                | ErrorCode::OutOfMemory
        ),
        _ => false,
    };
    StoreError {
        transient,
        message: e.to_string(),
    }
}

fn to_json<T: Serialize>(value: &T) -> StoreResult<String> {
    serde_json::to_string(value)
        .map_err(|e| StoreError::permanent(format!("cannot encode a record: {e}")))
}

fn from_json<T: DeserializeOwned>(what: &str, text: &str) -> StoreResult<T> {
    serde_json::from_str(text)
        .map_err(|e| StoreError::permanent(format!("cannot read {what} from the store: {e}")))
}

/// `finished_at` column of a run: set exactly when it has finished.
fn finished_at(run: &RunInfo) -> Option<&str> {
    run.status
        .is_finished()
        .then(|| run.timestamps.finished_at.as_deref().unwrap_or(""))
}

fn status_name(status: JobStatus) -> &'static str {
    status.as_str()
}

fn heights_blob(heights: &[f32]) -> Vec<u8> {
    heights.iter().flat_map(|h| h.to_le_bytes()).collect()
}

fn heights_of(blob: &[u8]) -> Vec<f32> {
    blob.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Takes the next number of sequence `name` (never reused, even after the
/// item is removed).
fn next_seq(tx: &Transaction<'_>, name: &str) -> StoreResult<u64> {
    tx.query_row(
        "UPDATE sequences SET next = next + 1 WHERE name = ?1 RETURNING next - 1",
        [name],
        |row| row.get::<_, i64>(0),
    )
    .map(|n| n as u64)
    .map_err(db_error)
}

/// One page of `sql` (`seq, record` rows, newest first, with parameters
/// `?1` the cursor, `?2` the status or NULL, `?3` the row limit): one row
/// more than `limit` is read to know whether another page follows.
fn read_page<T: DeserializeOwned>(
    conn: &Connection,
    sql: &str,
    what: &str,
    status: Option<JobStatus>,
    cursor: Option<u64>,
    limit: usize,
) -> StoreResult<Page<T>> {
    let upper = cursor.map_or(i64::MAX, |c| c.min(i64::MAX as u64) as i64);
    let mut stmt = conn.prepare(sql).map_err(db_error)?;
    let rows = stmt
        .query_map(
            params![
                upper,
                status.map(status_name),
                (limit as i64).saturating_add(1)
            ],
            |row| Ok((row.get::<_, i64>(0)?, row.get::<_, String>(1)?)),
        )
        .map_err(db_error)?;
    let mut items = Vec::new();
    for row in rows {
        let (seq, record) = row.map_err(db_error)?;
        items.push((seq, from_json::<T>(what, &record)?));
    }
    let more = items.len() > limit;
    items.truncate(limit);
    Ok(Page {
        next_cursor: if more {
            items.last().map(|(seq, _)| seq.to_string())
        } else {
            None
        },
        items: items.into_iter().map(|(_, item)| item).collect(),
    })
}

fn open_connection(path: &Path, flags: OpenFlags) -> StoreResult<Connection> {
    let conn = Connection::open_with_flags(path, flags).map_err(db_error)?;
    conn.busy_timeout(Duration::from_secs(5))
        .map_err(db_error)?;
    conn.pragma_update(None, "synchronous", "FULL")
        .map_err(db_error)?;
    Ok(conn)
}

impl SqliteStore {
    /// Opens (creating it and its directory if needed) the database at
    /// `path`, brings its schema up to [`SCHEMA_VERSION`] and loads the
    /// terrains.
    pub fn open(path: impl AsRef<Path>) -> StoreResult<SqliteStore> {
        let path = path.as_ref().to_path_buf();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                StoreError::permanent(format!("cannot create {}: {e}", dir.display()))
            })?;
        }
        // Before anything touches the file: a second server stops here.
        let lock = super::lock::WriterLock::acquire(&path)?;
        let writer = open_connection(&path, OpenFlags::default())?;
        let mode: String = writer
            .query_row("PRAGMA journal_mode = WAL", [], |row| row.get(0))
            .map_err(db_error)?;
        if !mode.eq_ignore_ascii_case("wal") {
            return Err(StoreError::permanent(format!(
                "{} cannot use WAL mode (got {mode})",
                path.display()
            )));
        }
        migrate(&writer)?;
        let reader = open_connection(
            &path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )?;
        let terrains = load_terrains(&writer)?;
        Ok(SqliteStore {
            path,
            writer: Mutex::new(writer),
            reader: Mutex::new(reader),
            terrains: RwLock::new(terrains),
            _lock: lock,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    // A panic while holding a connection leaves it usable (a transaction
    // in progress rolls back when dropped).
    fn writer(&self) -> MutexGuard<'_, Connection> {
        self.writer.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn reader(&self) -> MutexGuard<'_, Connection> {
        self.reader.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Runs `work` in one IMMEDIATE transaction on the writer connection.
    fn write<T>(&self, work: impl FnOnce(&Transaction<'_>) -> StoreResult<T>) -> StoreResult<T> {
        let mut conn = self.writer();
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(db_error)?;
        let value = work(&tx)?;
        tx.commit().map_err(db_error)?;
        Ok(value)
    }

    fn read_job(conn: &Connection, seq: u64, id: &str) -> StoreResult<Option<Job>> {
        let row = conn
            .query_row(
                "SELECT record, result FROM jobs WHERE seq = ?1 AND id = ?2",
                params![seq as i64, id],
                |row| Ok((row.get::<_, String>(0)?, row.get::<_, Option<String>>(1)?)),
            )
            .optional()
            .map_err(db_error)?;
        let Some((record, result)) = row else {
            return Ok(None);
        };
        let mut job: Job = from_json("a job", &record)?;
        if let Some(result) = result {
            job.result = Some(from_json::<PlanResult>("a job's result", &result)?);
        }
        Ok(Some(job))
    }

    fn write_job(tx: &Transaction<'_>, seq: u64, job: &Job) -> StoreResult<()> {
        let record = to_json(&job.summary())?;
        let result = job.result.as_ref().map(to_json).transpose()?;
        tx.execute(
            "UPDATE jobs SET status = ?2, finished_at = ?3, record = ?4, result = ?5 WHERE seq = ?1",
            params![
                seq as i64,
                status_name(job.run.status),
                finished_at(&job.run),
                record,
                result
            ],
        )
        .map_err(db_error)?;
        Ok(())
    }

    fn read_study(conn: &Connection, seq: u64, id: &str) -> StoreResult<Option<Study>> {
        let record = conn
            .query_row(
                "SELECT record FROM studies WHERE seq = ?1 AND id = ?2",
                params![seq as i64, id],
                |row| row.get::<_, String>(0),
            )
            .optional()
            .map_err(db_error)?;
        record.map(|r| from_json("a study", &r)).transpose()
    }

    fn terrains(&self) -> std::sync::RwLockReadGuard<'_, Collection<TerrainRecord>> {
        self.terrains.read().unwrap_or_else(PoisonError::into_inner)
    }

    fn terrain_seq(terrains: &Collection<TerrainRecord>, id: &str) -> Option<u64> {
        match parse_id(TERRAIN_PREFIX, id) {
            Some(seq) => terrains.items.contains_key(&seq).then_some(seq),
            None => terrains
                .items
                .iter()
                .find(|(_, t)| t.id == id)
                .map(|(seq, _)| *seq),
        }
    }

    fn unfinished<T: DeserializeOwned, R: DeserializeOwned>(
        &self,
        table: &str,
        what: &str,
    ) -> StoreResult<Vec<(T, R)>> {
        let conn = self.reader();
        let sql = format!(
            "SELECT record, recipe FROM {table} WHERE status IN ('queued', 'running') ORDER BY seq"
        );
        let mut stmt = conn.prepare(&sql).map_err(db_error)?;
        let rows = stmt
            .query_map([], |row| {
                Ok((row.get::<_, String>(0)?, row.get::<_, String>(1)?))
            })
            .map_err(db_error)?;
        let mut out = Vec::new();
        for row in rows {
            let (record, recipe) = row.map_err(db_error)?;
            out.push((from_json(what, &record)?, from_json(what, &recipe)?));
        }
        Ok(out)
    }
}

/// Keeps `key` as the key of `resource` (replacing an expired use).
fn keep_key(tx: &Transaction<'_>, key: &KeyRecord, resource: &str) -> StoreResult<()> {
    tx.execute(
        "INSERT OR REPLACE INTO idempotency_keys
         (scope, key, fingerprint, resource, created_at) VALUES (?1, ?2, ?3, ?4, ?5)",
        params![
            key.scope.as_str(),
            key.key,
            key.fingerprint,
            resource,
            key.created_at
        ],
    )
    .map_err(db_error)?;
    Ok(())
}

fn migrate(conn: &Connection) -> StoreResult<()> {
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |row| row.get(0))
        .map_err(db_error)?;
    if version > SCHEMA_VERSION {
        return Err(StoreError::permanent(format!(
            "the database has schema version {version}, newer than this build's \
             {SCHEMA_VERSION}: upgrade ridgeline or restore a backup"
        )));
    }
    for (from, step) in MIGRATIONS.iter().enumerate().skip(version as usize) {
        let to = from as i64 + 1;
        conn.execute_batch(&format!(
            "BEGIN IMMEDIATE; {step}; PRAGMA user_version = {to}; COMMIT;"
        ))
        .map_err(|e| {
            let _ = conn.execute_batch("ROLLBACK");
            StoreError::permanent(format!("migrating the schema to version {to}: {e}"))
        })?;
        tracing::info!(version = to, "store schema migrated");
    }
    Ok(())
}

fn load_terrains(conn: &Connection) -> StoreResult<Collection<TerrainRecord>> {
    let mut terrains = Collection::new();
    terrains.next = conn
        .query_row(
            "SELECT next FROM sequences WHERE name = 'terrains'",
            [],
            |row| row.get::<_, i64>(0),
        )
        .map_err(db_error)? as u64;
    let mut stmt = conn
        .prepare("SELECT seq, id, created_at, meta, heights FROM terrains WHERE builtin = 0")
        .map_err(db_error)?;
    let rows = stmt
        .query_map([], |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, String>(2)?,
                row.get::<_, String>(3)?,
                row.get::<_, Option<Vec<u8>>>(4)?,
            ))
        })
        .map_err(db_error)?;
    for row in rows {
        let (seq, id, created_at, meta, heights) = row.map_err(db_error)?;
        let meta: TerrainMeta = from_json("a terrain", &meta)?;
        let heights = heights_of(&heights.unwrap_or_default());
        let grid = Terrain::new(
            meta.name,
            meta.cols,
            meta.rows,
            meta.cell_size,
            meta.origin,
            heights,
        )
        .map_err(|e| StoreError::permanent(format!("terrain {id} in the store: {e}")))?
        .with_filled_cells(meta.filled_cells);
        terrains.items.insert(
            seq as u64,
            TerrainRecord {
                id,
                builtin: false,
                created_at,
                terrain: Arc::new(grid),
                geo: meta.geo,
            },
        );
    }
    Ok(terrains)
}

impl Store for SqliteStore {
    fn insert_job(
        &self,
        build: &mut dyn FnMut(String) -> Job,
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job> {
        let recipe = to_json(recipe)?;
        self.write(|tx| {
            let seq = next_seq(tx, "jobs")?;
            let job = build(format!("{JOB_PREFIX}{seq}"));
            tx.execute(
                "INSERT INTO jobs (seq, id, status, terrain, finished_at, record, result, recipe)
                 VALUES (?1, ?2, ?3, ?4, NULL, '{}', NULL, ?5)",
                params![
                    seq as i64,
                    job.run.id,
                    status_name(job.run.status),
                    job.run.terrain,
                    recipe
                ],
            )
            .map_err(db_error)?;
            Self::write_job(tx, seq, &job)?;
            if let Some(key) = key {
                keep_key(tx, key, &job.run.id)?;
            }
            Ok(job)
        })
    }

    fn job(&self, id: &str) -> StoreResult<Option<Job>> {
        let Some(seq) = parse_id(JOB_PREFIX, id) else {
            return Ok(None);
        };
        Self::read_job(&self.reader(), seq, id)
    }

    fn job_recipe(&self, id: &str) -> StoreResult<Option<JobRecipe>> {
        let conn = self.reader();
        let recipe: Option<String> = conn
            .query_row("SELECT recipe FROM jobs WHERE id = ?1", [id], |row| {
                row.get(0)
            })
            .optional()
            .map_err(db_error)?;
        recipe.map(|r| from_json("a job's recipe", &r)).transpose()
    }

    fn remove_job(&self, id: &str) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM jobs WHERE id = ?1", [id])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_job(&self, id: &str, change: &mut dyn FnMut(&mut Job)) -> StoreResult<Option<Job>> {
        let Some(seq) = parse_id(JOB_PREFIX, id) else {
            return Ok(None);
        };
        self.write(|tx| {
            let Some(mut job) = Self::read_job(tx, seq, id)? else {
                return Ok(None);
            };
            change(&mut job);
            Self::write_job(tx, seq, &job)?;
            Ok(Some(job))
        })
    }

    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>> {
        read_page(
            &self.reader(),
            "SELECT seq, record FROM jobs WHERE seq < ?1 AND (?2 IS NULL OR status = ?2)
             ORDER BY seq DESC LIMIT ?3",
            "a job",
            status,
            cursor,
            limit,
        )
    }

    fn unfinished_jobs(&self) -> StoreResult<Vec<(Job, JobRecipe)>> {
        self.unfinished("jobs", "a job")
    }

    fn insert_study(
        &self,
        build: &mut dyn FnMut(String) -> Study,
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study> {
        let recipe = to_json(recipe)?;
        self.write(|tx| {
            let seq = next_seq(tx, "studies")?;
            let study = build(format!("{STUDY_PREFIX}{seq}"));
            tx.execute(
                "INSERT INTO studies (seq, id, status, terrain, finished_at, record, recipe)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    seq as i64,
                    study.run.id,
                    status_name(study.run.status),
                    study.run.terrain,
                    finished_at(&study.run),
                    to_json(&study)?,
                    recipe
                ],
            )
            .map_err(db_error)?;
            if let Some(key) = key {
                keep_key(tx, key, &study.run.id)?;
            }
            Ok(study)
        })
    }

    fn study(&self, id: &str) -> StoreResult<Option<Study>> {
        let Some(seq) = parse_id(STUDY_PREFIX, id) else {
            return Ok(None);
        };
        Self::read_study(&self.reader(), seq, id)
    }

    fn list_studies(
        &self,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>> {
        // The table stays in the file: json_remove drops it before decoding.
        read_page(
            &self.reader(),
            "SELECT seq, json_remove(record, '$.result') FROM studies
             WHERE seq < ?1 AND (?2 IS NULL OR status = ?2)
             ORDER BY seq DESC LIMIT ?3",
            "a study",
            status,
            cursor,
            limit,
        )
    }

    fn remove_study(&self, id: &str) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM studies WHERE id = ?1", [id])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_study(
        &self,
        id: &str,
        change: &mut dyn FnMut(&mut Study),
    ) -> StoreResult<Option<Study>> {
        let Some(seq) = parse_id(STUDY_PREFIX, id) else {
            return Ok(None);
        };
        self.write(|tx| {
            let Some(mut study) = Self::read_study(tx, seq, id)? else {
                return Ok(None);
            };
            change(&mut study);
            tx.execute(
                "UPDATE studies SET status = ?2, finished_at = ?3, record = ?4 WHERE seq = ?1",
                params![
                    seq as i64,
                    status_name(study.run.status),
                    finished_at(&study.run),
                    to_json(&study)?
                ],
            )
            .map_err(db_error)?;
            Ok(Some(study))
        })
    }

    fn unfinished_studies(&self) -> StoreResult<Vec<(Study, StudyRecipe)>> {
        self.unfinished("studies", "a study")
    }

    fn insert_terrain(
        &self,
        build: &mut dyn FnMut(String) -> TerrainRecord,
    ) -> StoreResult<TerrainRecord> {
        // The cache lock is held across the write so listings never see a
        // terrain the file does not have.
        let mut terrains = self
            .terrains
            .write()
            .unwrap_or_else(PoisonError::into_inner);
        let record = self.write(|tx| {
            let seq = next_seq(tx, "terrains")?;
            let record = build(format!("{TERRAIN_PREFIX}{seq}"));
            let grid = &record.terrain;
            let meta = TerrainMeta {
                name: grid.name().to_string(),
                cols: grid.cols(),
                rows: grid.rows(),
                cell_size: grid.cell_size(),
                origin: grid.origin(),
                filled_cells: grid.filled_cells(),
                geo: record.geo.clone(),
            };
            tx.execute(
                "INSERT INTO terrains (seq, id, builtin, created_at, meta, heights)
                 VALUES (?1, ?2, 0, ?3, ?4, ?5)",
                params![
                    seq as i64,
                    record.id,
                    record.created_at,
                    to_json(&meta)?,
                    heights_blob(grid.heights())
                ],
            )
            .map_err(db_error)?;
            Ok((seq, record))
        })?;
        terrains.items.insert(record.0, record.1.clone());
        terrains.next = terrains.next.max(record.0 + 1);
        Ok(record.1)
    }

    fn put_builtin_terrain(&self, record: &TerrainRecord) -> StoreResult<()> {
        let mut terrains = self
            .terrains
            .write()
            .unwrap_or_else(PoisonError::into_inner);
        let seq = self.write(|tx| {
            let known = tx
                .query_row(
                    "SELECT seq FROM terrains WHERE id = ?1",
                    [&record.id],
                    |row| row.get::<_, i64>(0),
                )
                .optional()
                .map_err(db_error)?;
            if let Some(seq) = known {
                return Ok(seq as u64);
            }
            let seq = next_seq(tx, "terrains")?;
            tx.execute(
                "INSERT INTO terrains (seq, id, builtin, created_at, meta, heights)
                 VALUES (?1, ?2, 1, ?3, '{}', NULL)",
                params![seq as i64, record.id, record.created_at],
            )
            .map_err(db_error)?;
            Ok(seq)
        })?;
        terrains.items.insert(seq, record.clone());
        terrains.next = terrains.next.max(seq + 1);
        Ok(())
    }

    fn terrain(&self, id: &str) -> StoreResult<Option<TerrainRecord>> {
        let terrains = self.terrains();
        Ok(Self::terrain_seq(&terrains, id).and_then(|seq| terrains.items.get(&seq).cloned()))
    }

    fn list_terrains(&self, cursor: Option<u64>, limit: usize) -> StoreResult<Page<TerrainRecord>> {
        Ok(self
            .terrains()
            .page(|_| true, TerrainRecord::clone, cursor, limit))
    }

    fn delete_terrain(&self, id: &str) -> Result<(), DeleteError> {
        let mut terrains = self
            .terrains
            .write()
            .unwrap_or_else(PoisonError::into_inner);
        let seq = Self::terrain_seq(&terrains, id).ok_or(DeleteError::NotFound)?;
        if terrains.items.get(&seq).is_some_and(|t| t.builtin) {
            return Err(DeleteError::Builtin);
        }
        let user = self.write(|tx| {
            let user = tx
                .query_row(
                    "SELECT id FROM (
                         SELECT id, seq, 0 AS kind FROM jobs
                         WHERE terrain = ?1 AND status IN ('queued', 'running')
                         UNION ALL
                         SELECT id, seq, 1 AS kind FROM studies
                         WHERE terrain = ?1 AND status IN ('queued', 'running'))
                     ORDER BY kind, seq LIMIT 1",
                    [id],
                    |row| row.get::<_, String>(0),
                )
                .optional()
                .map_err(db_error)?;
            if user.is_none() {
                tx.execute("DELETE FROM terrains WHERE seq = ?1", [seq as i64])
                    .map_err(db_error)?;
            }
            Ok(user)
        })?;
        if let Some(user) = user {
            return Err(DeleteError::InUse(user));
        }
        terrains.items.remove(&seq);
        Ok(())
    }

    fn idempotency_key(&self, scope: KeyScope, key: &str) -> StoreResult<Option<KeyRecord>> {
        self.reader()
            .query_row(
                "SELECT fingerprint, resource, created_at FROM idempotency_keys
                 WHERE scope = ?1 AND key = ?2",
                params![scope.as_str(), key],
                |row| {
                    Ok(KeyRecord {
                        scope,
                        key: key.to_string(),
                        fingerprint: row.get(0)?,
                        resource: row.get(1)?,
                        created_at: row.get(2)?,
                    })
                },
            )
            .optional()
            .map_err(db_error)
    }

    fn set_idempotency_key(&self, record: &KeyRecord) -> StoreResult<()> {
        self.write(|tx| keep_key(tx, record, &record.resource))
    }

    fn prune(&self, retention: &Retention) -> StoreResult<usize> {
        self.write(|tx| {
            let mut forgotten = 0;
            for table in ["jobs", "studies"] {
                if let Some(before) = &retention.finished_before {
                    forgotten += tx
                        .execute(
                            &format!(
                                "DELETE FROM {table} WHERE finished_at IS NOT NULL AND finished_at < ?1"
                            ),
                            [before],
                        )
                        .map_err(db_error)?;
                }
                forgotten += tx
                    .execute(
                        &format!(
                            "DELETE FROM {table} WHERE seq IN (
                                 SELECT seq FROM {table} WHERE finished_at IS NOT NULL
                                 ORDER BY seq DESC LIMIT -1 OFFSET ?1)"
                        ),
                        [retention.keep as i64],
                    )
                    .map_err(db_error)?;
            }
            if let Some(before) = &retention.keys_before {
                tx.execute(
                    "DELETE FROM idempotency_keys WHERE created_at < ?1",
                    [before],
                )
                .map_err(db_error)?;
            }
            tx.execute_batch(
                "DELETE FROM idempotency_keys WHERE scope = 'jobs'
                     AND resource NOT IN (SELECT id FROM jobs);
                 DELETE FROM idempotency_keys WHERE scope = 'studies'
                     AND resource NOT IN (SELECT id FROM studies);",
            )
            .map_err(db_error)?;
            Ok(forgotten)
        })
    }

    fn insert_webhook(&self, webhook: &PendingWebhook) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute(
                "INSERT OR IGNORE INTO webhooks (id, url, event, body, created_at)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    webhook.id,
                    webhook.url,
                    webhook.event,
                    webhook.body,
                    webhook.created_at
                ],
            )
            .map_err(db_error)?;
            Ok(())
        })
    }

    fn remove_webhook(&self, id: &str) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM webhooks WHERE id = ?1", [id])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn pending_webhooks(&self, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let conn = self.reader();
        let mut statement = conn
            .prepare("SELECT id, url, event, body, created_at FROM webhooks ORDER BY seq LIMIT ?1")
            .map_err(db_error)?;
        let rows = statement
            .query_map([limit.min(i64::MAX as usize) as i64], |row| {
                Ok(PendingWebhook {
                    id: row.get(0)?,
                    url: row.get(1)?,
                    event: row.get(2)?,
                    body: row.get(3)?,
                    created_at: row.get(4)?,
                })
            })
            .map_err(db_error)?;
        rows.collect::<Result<_, _>>().map_err(db_error)
    }

    fn pending_webhook_count(&self) -> StoreResult<usize> {
        self.reader()
            .query_row("SELECT count(*) FROM webhooks", [], |row| {
                row.get::<_, i64>(0)
            })
            .map(|n| n as usize)
            .map_err(db_error)
    }

    fn is_ready(&self) -> bool {
        // Reads the file, not just the connection.
        self.reader()
            .query_row("SELECT count(*) FROM sequences", [], |row| {
                row.get::<_, i64>(0)
            })
            .is_ok()
    }
}
