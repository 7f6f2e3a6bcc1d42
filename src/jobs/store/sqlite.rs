//! The durable store: an embedded SQLite file (WAL mode).
//!
//! Jobs and studies are JSON text columns (so new fields round-trip without
//! schema changes) beside indexed `status` / `finished_at` / `terrain`
//! columns and their `attempts`; a job's result is a column of its own so
//! listings never read it. Uploaded terrains keep their heights as a
//! little-endian `f32` blob beside their metadata (size, statistics, CRS);
//! only the metadata is held in memory, and a grid is decoded when asked
//! for ([`Store::terrain_grid`]; the job service caches decoded grids).
//! Built-in terrains keep only their id and place in the listing: their
//! heights come from the code at every start.
//!
//! Durability: `journal_mode=WAL` with `synchronous=FULL`, so a commit
//! (a job accepted before its 202, every state change) survives a killed
//! process *and* a power loss or kernel crash; NORMAL would survive the
//! first only. Writes happen on state changes (a handful per job), so the
//! fsync per commit costs little. One writer connection (behind a mutex)
//! and one reader connection: WAL lets reads proceed while a write commits.

pub(super) mod schema;

use super::collection::Collection;
use super::encoding::{
    finished_at, from_json, heights_blob, heights_of, parse_id, seq_param, status_name, to_json,
};
use super::{
    cancel_run, Claimed, DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope,
    NewTerrain, PendingWebhook, Retention, Store, StoreError, StoreResult, StudyRecipe,
    TerrainQuota, TerrainUsage,
};
use crate::jobs::fan_out::fan_out;
use crate::jobs::ids::{JobId, StudyId, TerrainId};
use crate::jobs::model::{Job, JobStatus, Lease, Page, Study, TerrainRecord};
use crate::jobs::owner::Owner;
use crate::jobs::time::{unix_ms, Timestamp};
use crate::planning::PlanResult;
use crate::terrain::Terrain;
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, Transaction};
use schema::{migrate, TerrainMeta};
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, RwLock};
use std::time::Duration;

/// Uploaded terrains' metadata and the built-ins' grids, in the order of
/// their rows: what the store holds in memory.
#[derive(Default)]
struct Terrains {
    records: Collection<TerrainId, TerrainRecord>,
    builtin_grids: HashMap<TerrainId, Arc<Terrain>>,
}

impl Terrains {
    /// The uploaded terrains' count and bytes (of `owner` only, if given).
    fn usage(&self, owner: Option<&Owner>) -> TerrainUsage {
        let mut usage = TerrainUsage::default();
        let counted = |t: &&TerrainRecord| !t.builtin && t.is_visible_in(owner);
        for t in self.records.values().filter(counted) {
            usage.count += 1;
            usage.bytes += t.stored_bytes();
        }
        usage
    }
}

pub struct SqliteStore {
    path: PathBuf,
    writer: Mutex<Connection>,
    reader: Mutex<Connection>,
    terrains: RwLock<Terrains>,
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

// A timestamp is a text column, written as `Timestamp` writes it (fixed
// width, so `<` on the column is `<` in time).
impl rusqlite::ToSql for Timestamp {
    fn to_sql(&self, column: rusqlite::types::Assign<'_>) -> rusqlite::Result<()> {
        column.assign_transient_text(self.to_string())
    }
}

impl rusqlite::types::FromSql for Timestamp {
    fn column_result(value: rusqlite::types::ValueRef<'_>) -> rusqlite::types::FromSqlResult<Self> {
        value
            .as_str()?
            .parse()
            .map_err(|e| rusqlite::types::FromSqlError::Other(Box::new(e)))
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
        key_taken: false,
        message: e.to_string(),
    }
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
/// `?1` the cursor, `?2` the status or NULL, `?3` the row limit, `?4` the
/// owner or NULL): one row more than `limit` is read to know whether
/// another page follows.
fn read_page<T: DeserializeOwned>(
    conn: &Connection,
    sql: &str,
    what: &str,
    status: Option<JobStatus>,
    owner: Option<&Owner>,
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
                (limit as i64).saturating_add(1),
                owner.map(Owner::as_str)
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
    /// `path`, brings its schema up to [`schema::SCHEMA_VERSION`] and loads the
    /// terrains' metadata (not their heights).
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
        // This process alone uses the file (the lock above): deliveries a
        // dead one held are free to send.
        writer
            .execute("UPDATE webhooks SET held_until = NULL", [])
            .map_err(db_error)?;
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

    fn read_job(conn: &Connection, id: JobId) -> StoreResult<Option<Job>> {
        let row = conn
            .query_row(
                "SELECT json_set(record, '$.attempts', attempts), result FROM jobs WHERE id = ?1",
                params![id.to_string()],
                |row| Ok((row.get::<_, String>(0)?, row.get::<_, Option<String>>(1)?)),
            )
            .optional()
            .map_err(db_error)?;
        row.map(|(record, result)| job_from(&record, result.as_deref()))
            .transpose()
    }

    /// The recipe of row `id` of `table` (`what` names it in errors).
    fn read_recipe<R: DeserializeOwned>(
        conn: &Connection,
        table: &str,
        id: &str,
        what: &str,
    ) -> StoreResult<Option<R>> {
        let recipe: Option<String> = conn
            .query_row(
                &format!("SELECT recipe FROM {table} WHERE id = ?1"),
                [id],
                |row| row.get(0),
            )
            .optional()
            .map_err(db_error)?;
        recipe.map(|r| from_json(what, &r)).transpose()
    }

    fn write_job(tx: &Transaction<'_>, job: &Job) -> StoreResult<()> {
        let record = to_json(&job.summary())?;
        let result = job.result.as_ref().map(to_json).transpose()?;
        tx.execute(
            "UPDATE jobs SET status = ?2, finished_at = ?3, record = ?4, result = ?5, attempts = ?6
             WHERE id = ?1",
            params![
                job.id.to_string(),
                status_name(job.run.status),
                finished_at(&job.run),
                record,
                result,
                job.run.attempts
            ],
        )
        .map_err(db_error)?;
        Ok(())
    }

    /// Stores a new job (its recipe as JSON) after every row so far.
    fn insert_job_row(tx: &Transaction<'_>, job: &Job, recipe: &str) -> StoreResult<()> {
        let seq = next_seq(tx, "jobs")?;
        tx.execute(
            "INSERT INTO jobs
             (seq, id, status, terrain, finished_at, record, result, recipe, owner, study)
             VALUES (?1, ?2, ?3, ?4, NULL, '{}', NULL, ?5, ?6, ?7)",
            params![
                seq_param(seq),
                job.id.to_string(),
                status_name(job.run.status),
                job.run.terrain.to_string(),
                recipe,
                job.run.owner.as_ref().map(Owner::as_str),
                job.study_run.map(|r| r.study.to_string())
            ],
        )
        .map_err(db_error)?;
        Self::write_job(tx, job)
    }

    /// Starts a queued study and queues the jobs of its runs
    /// ([`fan_out`]).
    fn fan_out(tx: &Transaction<'_>, id: &str) -> StoreResult<()> {
        let Some(mut study) = Self::read_study(tx, parse_id("a study", id)?)? else {
            return Ok(());
        };
        let Some(recipe) = Self::read_recipe::<StudyRecipe>(tx, "studies", id, "a study's recipe")?
        else {
            return Ok(());
        };
        let runs = fan_out(&mut study, &recipe);
        Self::write_study(tx, &study)?;
        let run_recipe = to_json(&JobRecipe {
            scenario: recipe.scenario,
        })?;
        for job in &runs {
            Self::insert_job_row(tx, job, &run_recipe)?;
        }
        Ok(())
    }

    fn read_study(conn: &Connection, id: StudyId) -> StoreResult<Option<Study>> {
        let record = conn
            .query_row(
                "SELECT json_set(record, '$.attempts', attempts) FROM studies WHERE id = ?1",
                params![id.to_string()],
                |row| row.get::<_, String>(0),
            )
            .optional()
            .map_err(db_error)?;
        record.map(|r| from_json("a study", &r)).transpose()
    }

    fn write_study(tx: &Transaction<'_>, study: &Study) -> StoreResult<()> {
        tx.execute(
            "UPDATE studies SET status = ?2, finished_at = ?3, record = ?4, attempts = ?5
             WHERE id = ?1",
            params![
                study.id.to_string(),
                status_name(study.run.status),
                finished_at(&study.run),
                to_json(study)?,
                study.run.attempts
            ],
        )
        .map_err(db_error)?;
        Ok(())
    }

    /// The oldest queued row of `table`: its creation time and id.
    fn oldest_queued(
        tx: &Transaction<'_>,
        table: &str,
    ) -> StoreResult<Option<(Timestamp, String)>> {
        tx.query_row(
            &format!(
                "SELECT json_extract(record, '$.created_at'), id FROM {table}
                 WHERE status = 'queued' ORDER BY seq LIMIT 1"
            ),
            [],
            |row| Ok((row.get::<_, Timestamp>(0)?, row.get::<_, String>(1)?)),
        )
        .optional()
        .map_err(db_error)
    }

    fn terrains(&self) -> std::sync::RwLockReadGuard<'_, Terrains> {
        self.terrains.read().unwrap_or_else(PoisonError::into_inner)
    }

    fn terrains_mut(&self) -> std::sync::RwLockWriteGuard<'_, Terrains> {
        self.terrains
            .write()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Decodes an uploaded terrain's heights from the file.
    fn decode_terrain(&self, seq: u64, record: &TerrainRecord) -> StoreResult<Option<Terrain>> {
        let heights: Option<Option<Vec<u8>>> = self
            .reader()
            .query_row(
                "SELECT heights FROM terrains WHERE seq = ?1 AND builtin = 0",
                [seq_param(seq)],
                |row| row.get(0),
            )
            .optional()
            .map_err(db_error)?;
        let Some(heights) = heights else {
            return Ok(None);
        };
        let info = &record.info;
        let grid = Terrain::new(
            info.name.clone(),
            info.cols,
            info.rows,
            info.cell_size,
            info.origin,
            heights_of(&heights.unwrap_or_default()),
        )
        .map_err(|e| StoreError::permanent(format!("terrain {} in the store: {e}", record.id)))?
        .with_filled_cells(info.filled_cells);
        Ok(Some(grid))
    }

    fn unfinished<T: DeserializeOwned, R: DeserializeOwned>(
        &self,
        table: &str,
        what: &str,
    ) -> StoreResult<Vec<(T, R)>> {
        let conn = self.reader();
        let sql = format!(
            "SELECT json_set(record, '$.attempts', attempts), recipe FROM {table}
             WHERE status IN ('queued', 'running') ORDER BY seq"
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

/// A job from its record and its result column.
fn job_from(record: &str, result: Option<&str>) -> StoreResult<Job> {
    let mut job: Job = from_json("a job", record)?;
    if let Some(result) = result {
        job.result = Some(from_json::<PlanResult>("a job's result", result)?);
    }
    Ok(job)
}

/// Keeps `key` as the key of `resource` (replacing an expired use).
fn keep_key(tx: &Transaction<'_>, key: &KeyRecord, resource: &str) -> StoreResult<()> {
    let kept = tx
        .execute(
            "INSERT INTO idempotency_keys
             (scope, key, fingerprint, resource, created_at) VALUES (?1, ?2, ?3, ?4, ?5)
             ON CONFLICT (scope, key) DO UPDATE SET fingerprint = excluded.fingerprint,
                 resource = excluded.resource, created_at = excluded.created_at
             WHERE idempotency_keys.created_at IS ?6",
            params![
                key.scope.as_str(),
                key.key,
                key.fingerprint,
                resource,
                key.created_at,
                key.replaces
            ],
        )
        .map_err(db_error)?;
    if kept == 0 {
        return Err(StoreError::key_taken(key));
    }
    Ok(())
}

/// A pending webhook from `SELECT id, url, event, body, created_at`.
fn webhook_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<PendingWebhook> {
    Ok(PendingWebhook {
        id: row.get(0)?,
        url: row.get(1)?,
        event: row.get(2)?,
        body: row.get(3)?,
        created_at: row.get(4)?,
    })
}

/// The uploaded terrains' metadata, without their heights.
fn load_terrains(conn: &Connection) -> StoreResult<Terrains> {
    let mut terrains = Terrains::default();
    let mut stmt = conn
        .prepare("SELECT seq, id, created_at, meta FROM terrains WHERE builtin = 0")
        .map_err(db_error)?;
    let rows = stmt
        .query_map([], |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, Timestamp>(2)?,
                row.get::<_, String>(3)?,
            ))
        })
        .map_err(db_error)?;
    for row in rows {
        let (seq, id, created_at, meta) = row.map_err(db_error)?;
        let meta: TerrainMeta = from_json("a terrain", &meta)?;
        let id: TerrainId = parse_id("a terrain", &id)?;
        let record = TerrainRecord {
            id: id.clone(),
            builtin: false,
            created_at,
            info: meta.info,
            geo: meta.geo,
            owner: meta.owner,
        };
        terrains.records.put(seq as u64, id, record);
    }
    Ok(terrains)
}

impl Store for SqliteStore {
    fn insert_job(
        &self,
        build: &mut (dyn FnMut(JobId) -> Job + Send),
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job> {
        let recipe = to_json(recipe)?;
        self.write(|tx| {
            let job = build(JobId::fresh());
            Self::insert_job_row(tx, &job, &recipe)?;
            if let Some(key) = key {
                keep_key(tx, key, &job.id.to_string())?;
            }
            Ok(job)
        })
    }

    fn job(&self, id: JobId) -> StoreResult<Option<Job>> {
        Self::read_job(&self.reader(), id)
    }

    fn job_recipe(&self, id: JobId) -> StoreResult<Option<JobRecipe>> {
        Self::read_recipe(&self.reader(), "jobs", &id.to_string(), "a job's recipe")
    }

    fn remove_job(&self, id: JobId) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM jobs WHERE id = ?1", [id.to_string()])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_job(
        &self,
        id: JobId,
        change: &mut (dyn FnMut(&mut Job) + Send),
    ) -> StoreResult<Option<Job>> {
        self.write(|tx| {
            let Some(mut job) = Self::read_job(tx, id)? else {
                return Ok(None);
            };
            change(&mut job);
            Self::write_job(tx, &job)?;
            Ok(Some(job))
        })
    }

    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>> {
        read_page(
            &self.reader(),
            "SELECT seq, json_set(record, '$.attempts', attempts) FROM jobs
             WHERE seq < ?1 AND (?2 IS NULL OR status = ?2) AND (?4 IS NULL OR owner = ?4)
                 AND study IS NULL
             ORDER BY seq DESC LIMIT ?3",
            "a job",
            status,
            owner,
            cursor,
            limit,
        )
    }

    fn running_jobs(&self) -> StoreResult<Vec<Job>> {
        let conn = self.reader();
        let mut stmt = conn
            .prepare(
                "SELECT json_set(record, '$.attempts', attempts) FROM jobs
                 WHERE status = 'running' ORDER BY seq",
            )
            .map_err(db_error)?;
        let rows = stmt
            .query_map([], |row| row.get::<_, String>(0))
            .map_err(db_error)?;
        let mut jobs = Vec::new();
        for row in rows {
            jobs.push(from_json("a job", &row.map_err(db_error)?)?);
        }
        Ok(jobs)
    }

    fn unfinished_jobs(&self) -> StoreResult<Vec<(Job, JobRecipe)>> {
        self.unfinished("jobs", "a job")
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        self.write(|tx| loop {
            let job = Self::oldest_queued(tx, "jobs")?;
            match (job, Self::oldest_queued(tx, "studies")?) {
                (j, Some(s)) if j.as_ref().is_none_or(|j| s.0 < j.0) => Self::fan_out(tx, &s.1)?,
                (Some(j), _) => {
                    let Some(mut job) = Self::read_job(tx, parse_id("a job", &j.1)?)? else {
                        return Ok(None);
                    };
                    job.run.claim(lease);
                    Self::write_job(tx, &job)?;
                    let Some(recipe) = Self::read_recipe(tx, "jobs", &j.1, "a job's recipe")?
                    else {
                        return Ok(None);
                    };
                    return Ok(Some(Claimed { job, recipe }));
                }
                (None, _) => return Ok(None),
            }
        })
    }

    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize> {
        self.reader()
            .query_row(
                "SELECT (SELECT count(*) FROM jobs
                         WHERE status = 'queued' AND study IS NULL
                             AND (?1 IS NULL OR owner = ?1))
                      + (SELECT count(*) FROM studies
                         WHERE status = 'queued' AND (?1 IS NULL OR owner = ?1))",
                [owner.map(Owner::as_str)],
                |row| row.get::<_, i64>(0),
            )
            .map(|n| n as usize)
            .map_err(db_error)
    }

    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>> {
        self.write(|tx| {
            let ids: Vec<String> = {
                let mut stmt = tx
                    .prepare(
                        "SELECT id FROM jobs WHERE study = ?1
                         AND status IN ('queued', 'running') ORDER BY seq",
                    )
                    .map_err(db_error)?;
                let rows = stmt
                    .query_map([study.to_string()], |row| row.get(0))
                    .map_err(db_error)?;
                rows.collect::<Result<_, _>>().map_err(db_error)?
            };
            let mut running = Vec::new();
            for id in ids {
                let Some(mut job) = Self::read_job(tx, parse_id("a job", &id)?)? else {
                    continue;
                };
                if cancel_run(&mut job) {
                    Self::write_job(tx, &job)?;
                    if job.run.status == JobStatus::Running {
                        running.push(job.id);
                    }
                }
            }
            Ok(running)
        })
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        self.reader()
            .query_row(
                "SELECT count(*) FROM jobs WHERE status = 'queued' AND study IS NOT NULL",
                [],
                |row| row.get::<_, i64>(0),
            )
            .map(|n| n as usize)
            .map_err(db_error)
    }

    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>> {
        let conn = self.reader();
        let mut stmt = conn
            .prepare(
                "SELECT json_set(record, '$.attempts', attempts), CASE WHEN ?2 THEN result END
                 FROM jobs WHERE study = ?1 ORDER BY seq",
            )
            .map_err(db_error)?;
        let rows = stmt
            .query_map(params![study.to_string(), results], |row| {
                Ok((row.get::<_, String>(0)?, row.get::<_, Option<String>>(1)?))
            })
            .map_err(db_error)?;
        let mut runs = Vec::new();
        for row in rows {
            let (record, result) = row.map_err(db_error)?;
            runs.push(job_from(&record, result.as_deref())?);
        }
        runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
        Ok(runs)
    }

    fn insert_study(
        &self,
        build: &mut (dyn FnMut(StudyId) -> Study + Send),
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study> {
        let recipe = to_json(recipe)?;
        self.write(|tx| {
            let seq = next_seq(tx, "studies")?;
            let study = build(StudyId::fresh());
            let id = study.id.to_string();
            tx.execute(
                "INSERT INTO studies
                 (seq, id, status, terrain, finished_at, record, recipe, attempts, owner)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                params![
                    seq_param(seq),
                    id,
                    status_name(study.run.status),
                    study.run.terrain.to_string(),
                    finished_at(&study.run),
                    to_json(&study)?,
                    recipe,
                    study.run.attempts,
                    study.run.owner.as_ref().map(Owner::as_str)
                ],
            )
            .map_err(db_error)?;
            if let Some(key) = key {
                keep_key(tx, key, &id)?;
            }
            Ok(study)
        })
    }

    fn study(&self, id: StudyId) -> StoreResult<Option<Study>> {
        Self::read_study(&self.reader(), id)
    }

    fn list_studies(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>> {
        // The table stays in the file: json_remove drops it before decoding.
        read_page(
            &self.reader(),
            "SELECT seq, json_set(json_remove(record, '$.result'), '$.attempts', attempts) FROM studies
             WHERE seq < ?1 AND (?2 IS NULL OR status = ?2) AND (?4 IS NULL OR owner = ?4)
             ORDER BY seq DESC LIMIT ?3",
            "a study",
            status,
            owner,
            cursor,
            limit,
        )
    }

    fn remove_study(&self, id: StudyId) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM studies WHERE id = ?1", [id.to_string()])
                .map_err(db_error)?;
            tx.execute("DELETE FROM jobs WHERE study = ?1", [id.to_string()])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_study(
        &self,
        id: StudyId,
        change: &mut (dyn FnMut(&mut Study) + Send),
    ) -> StoreResult<Option<Study>> {
        self.write(|tx| {
            let Some(mut study) = Self::read_study(tx, id)? else {
                return Ok(None);
            };
            change(&mut study);
            Self::write_study(tx, &study)?;
            Ok(Some(study))
        })
    }

    fn unfinished_studies(&self) -> StoreResult<Vec<(Study, StudyRecipe)>> {
        self.unfinished("studies", "a study")
    }

    fn study_recipe(&self, id: StudyId) -> StoreResult<Option<StudyRecipe>> {
        Self::read_recipe(
            &self.reader(),
            "studies",
            &id.to_string(),
            "a study's recipe",
        )
    }

    fn insert_terrain(
        &self,
        new: &NewTerrain,
        quota: &TerrainQuota,
    ) -> Result<TerrainRecord, InsertTerrainError> {
        let info = new.grid.info();
        let meta = to_json(&TerrainMeta {
            info: info.clone(),
            geo: new.geo.clone(),
            owner: new.owner.clone(),
        })?;
        let heights = heights_blob(new.grid.heights());
        // The lock is held across the write so listings never see a
        // terrain the file does not have, and the quota is checked against
        // what the file holds.
        let mut terrains = self.terrains_mut();
        let record = self.write(|tx| {
            let (count, bytes): (i64, i64) = tx
                .query_row(
                    "SELECT count(*), coalesce(sum(bytes), 0) FROM terrains WHERE builtin = 0",
                    [],
                    |row| Ok((row.get(0)?, row.get(1)?)),
                )
                .map_err(db_error)?;
            let usage = TerrainUsage {
                count: count as usize,
                bytes: bytes as u64,
            };
            // The lock held makes the metadata in memory what the file has.
            let owned = new.owner.as_ref().map(|o| terrains.usage(Some(o)));
            if let Some(full) = quota.refuses(usage, owned, heights.len() as u64) {
                return Ok(Err(full));
            }
            let seq = next_seq(tx, "terrains")?;
            let record = TerrainRecord {
                id: TerrainId::fresh(),
                builtin: false,
                created_at: new.created_at,
                info,
                geo: new.geo.clone(),
                owner: new.owner.clone(),
            };
            tx.execute(
                "INSERT INTO terrains (seq, id, builtin, created_at, meta, heights, bytes)
                 VALUES (?1, ?2, 0, ?3, ?4, ?5, ?6)",
                params![
                    seq_param(seq),
                    record.id.to_string(),
                    record.created_at,
                    meta,
                    heights,
                    heights.len() as i64
                ],
            )
            .map_err(db_error)?;
            Ok(Ok((seq, record)))
        })??;
        let (seq, record) = record;
        terrains.records.put(seq, record.id.clone(), record.clone());
        Ok(record)
    }

    fn put_builtin_terrain(&self, record: &TerrainRecord, grid: Arc<Terrain>) -> StoreResult<()> {
        let mut terrains = self.terrains_mut();
        let seq = self.write(|tx| {
            let known = tx
                .query_row(
                    "SELECT seq FROM terrains WHERE id = ?1",
                    [record.id.to_string()],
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
                params![seq_param(seq), record.id.to_string(), record.created_at],
            )
            .map_err(db_error)?;
            Ok(seq)
        })?;
        terrains.records.put(seq, record.id.clone(), record.clone());
        terrains.builtin_grids.insert(record.id.clone(), grid);
        Ok(())
    }

    fn terrain(&self, id: &TerrainId) -> StoreResult<Option<TerrainRecord>> {
        let terrains = self.terrains();
        Ok(terrains.records.get(id).cloned())
    }

    fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>> {
        let (seq, record) = {
            let terrains = self.terrains();
            if let Some(grid) = terrains.builtin_grids.get(id) {
                return Ok(Some(Arc::clone(grid)));
            }
            match (terrains.records.seq(id), terrains.records.get(id)) {
                (Some(seq), Some(record)) => (seq, record.clone()),
                _ => return Ok(None),
            }
        };
        Ok(self.decode_terrain(seq, &record)?.map(Arc::new))
    }

    fn list_terrains(
        &self,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<TerrainRecord>> {
        Ok(self.terrains().records.page(
            |t| t.is_visible_in(owner),
            TerrainRecord::clone,
            cursor,
            limit,
        ))
    }

    fn terrain_usage(&self, owner: Option<&Owner>) -> StoreResult<TerrainUsage> {
        Ok(self.terrains().usage(owner))
    }

    fn delete_terrain(&self, id: &TerrainId) -> Result<(), DeleteError> {
        let mut terrains = self.terrains_mut();
        match terrains.records.get(id) {
            None => return Err(DeleteError::NotFound),
            Some(t) if t.builtin => return Err(DeleteError::Builtin),
            Some(_) => {}
        }
        // The terrain columns hold ids in their one spelling (schema
        // version 3 rewrote older aliases), so equal text is the equal id.
        let user = self.write(|tx| {
            let user = tx
                .query_row(
                    "SELECT id FROM (
                         SELECT id, seq, 0 AS kind FROM jobs
                         WHERE terrain = ?1 AND status IN ('queued', 'running')
                             AND study IS NULL
                         UNION ALL
                         SELECT id, seq, 1 AS kind FROM studies
                         WHERE terrain = ?1 AND status IN ('queued', 'running'))
                     ORDER BY kind, seq LIMIT 1",
                    [id.to_string()],
                    |row| row.get::<_, String>(0),
                )
                .optional()
                .map_err(db_error)?;
            if user.is_none() {
                tx.execute("DELETE FROM terrains WHERE id = ?1", [id.to_string()])
                    .map_err(db_error)?;
            }
            Ok(user)
        })?;
        if let Some(user) = user {
            return Err(DeleteError::InUse(user));
        }
        terrains.records.remove(id);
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
                        replaces: None,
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
            // A study's runs go with their study, not by themselves.
            for (table, counted) in [("jobs", "study IS NULL"), ("studies", "TRUE")] {
                if let Some(before) = &retention.finished_before {
                    forgotten += tx
                        .execute(
                            &format!(
                                "DELETE FROM {table} WHERE finished_at IS NOT NULL
                                     AND finished_at < ?1 AND {counted}"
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
                                     AND {counted}
                                 ORDER BY seq DESC LIMIT -1 OFFSET ?1)"
                        ),
                        [retention.keep as i64],
                    )
                    .map_err(db_error)?;
            }
            tx.execute(
                "DELETE FROM jobs WHERE study IS NOT NULL
                     AND study NOT IN (SELECT id FROM studies)",
                [],
            )
            .map_err(db_error)?;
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

    fn claim_webhooks(&self, lease: &Lease, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let now = i64::try_from(unix_ms()).unwrap_or(i64::MAX);
        let until = i64::try_from(lease.expires_at_ms).unwrap_or(i64::MAX);
        self.write(|tx| {
            let mut statement = tx
                .prepare(
                    "SELECT id, url, event, body, created_at FROM webhooks
                     WHERE held_until IS NULL OR held_until < ?1 ORDER BY seq LIMIT ?2",
                )
                .map_err(db_error)?;
            let rows = statement
                .query_map(
                    params![now, limit.min(i64::MAX as usize) as i64],
                    webhook_row,
                )
                .map_err(db_error)?;
            let claimed: Vec<PendingWebhook> = rows.collect::<Result<_, _>>().map_err(db_error)?;
            for w in &claimed {
                tx.execute(
                    "UPDATE webhooks SET held_until = ?2 WHERE id = ?1",
                    params![w.id, until],
                )
                .map_err(db_error)?;
            }
            Ok(claimed)
        })
    }

    fn pending_webhooks(&self, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let conn = self.reader();
        let mut statement = conn
            .prepare("SELECT id, url, event, body, created_at FROM webhooks ORDER BY seq LIMIT ?1")
            .map_err(db_error)?;
        let rows = statement
            .query_map([limit.min(i64::MAX as usize) as i64], webhook_row)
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
