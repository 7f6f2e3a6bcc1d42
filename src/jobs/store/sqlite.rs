//! The durable store: an embedded SQLite file (WAL mode).
//!
//! Runs (plan jobs, studies and the runs of studies) share one table: each
//! is a JSON text column (so new fields round-trip without schema changes)
//! beside its kind, indexed `status` / `finished_at` / `terrain` columns
//! and its `attempts`; a run's result is a column of its own so listings
//! never read it. Uploaded terrains keep their heights as a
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
    finished_at, from_json, heights_blob, heights_of, parse_id, recipe_column, recipe_of,
    run_columns, run_of, seq_param, status_name, to_json,
};
use super::{
    cancel_run, check_same_run, Claimed, DeleteError, InsertTerrainError, KeyRecord, KeyScope,
    NewTerrain, PendingWebhook, Recipe, Retention, Store, StoreError, StoreResult, TerrainQuota,
    TerrainUsage,
};
use crate::jobs::fan_out::fan_out;
use crate::jobs::ids::{JobId, StudyId, TerrainId};
use crate::jobs::model::{Job, JobStatus, Lease, Page, TerrainRecord};
use crate::jobs::owner::Owner;
use crate::jobs::run::{Run, RunId, RunKind};
use crate::jobs::time::{unix_ms, Timestamp};
use crate::terrain::Terrain;
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, Transaction};
use schema::{migrate, TerrainMeta};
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

    fn read_run(conn: &Connection, id: RunId) -> StoreResult<Option<Run>> {
        let row = conn
            .query_row(
                &format!("SELECT {RUN_COLUMNS} FROM runs WHERE id = ?1"),
                params![id.to_string()],
                run_row,
            )
            .optional()
            .map_err(db_error)?;
        row.map(|(kind, record, result)| run_of(&kind, &record, result.as_deref()))
            .transpose()
    }

    fn read_recipe(conn: &Connection, id: RunId) -> StoreResult<Option<Recipe>> {
        let row: Option<(String, String)> = conn
            .query_row(
                "SELECT kind, recipe FROM runs WHERE id = ?1",
                [id.to_string()],
                |row| Ok((row.get(0)?, row.get(1)?)),
            )
            .optional()
            .map_err(db_error)?;
        row.map(|(kind, recipe)| recipe_of(&kind, &recipe))
            .transpose()
    }

    fn write_run(tx: &Transaction<'_>, run: &Run) -> StoreResult<()> {
        let (record, result) = run_columns(run)?;
        let info = run.info();
        tx.execute(
            "UPDATE runs SET status = ?2, finished_at = ?3, record = ?4, result = ?5, attempts = ?6
             WHERE id = ?1",
            params![
                run.id().to_string(),
                status_name(info.status),
                finished_at(info),
                record,
                result,
                info.attempts
            ],
        )
        .map_err(db_error)?;
        Ok(())
    }

    /// Stores a new run (its recipe as JSON) after every row so far, to be
    /// claimed in its own turn or, for a study's run, in `turn` (its
    /// study's number).
    fn insert_run_row(
        tx: &Transaction<'_>,
        run: &Run,
        recipe: &str,
        turn: Option<i64>,
    ) -> StoreResult<()> {
        let seq = seq_param(next_seq(tx, "runs")?);
        let info = run.info();
        tx.execute(
            "INSERT INTO runs
             (seq, id, kind, status, terrain, finished_at, record, result, recipe, attempts,
              owner, study, turn)
             VALUES (?1, ?2, ?3, ?4, ?5, NULL, '{}', NULL, ?6, 0, ?7, ?8, ?9)",
            params![
                seq,
                run.id().to_string(),
                run.kind().as_str(),
                status_name(info.status),
                info.terrain.to_string(),
                recipe,
                info.owner.as_ref().map(Owner::as_str),
                run.study().map(|s| s.to_string()),
                turn.unwrap_or(seq)
            ],
        )
        .map_err(db_error)?;
        Self::write_run(tx, run)
    }

    /// Starts a queued study and queues the jobs of its runs
    /// ([`fan_out`]).
    fn fan_out(tx: &Transaction<'_>, id: StudyId) -> StoreResult<()> {
        let (Some(Run::Study(mut study)), Some(Recipe::Study(recipe))) = (
            Self::read_run(tx, id.into())?,
            Self::read_recipe(tx, id.into())?,
        ) else {
            return Ok(());
        };
        let turn: i64 = tx
            .query_row(
                "SELECT turn FROM runs WHERE id = ?1",
                [id.to_string()],
                |row| row.get(0),
            )
            .map_err(db_error)?;
        let runs = fan_out(&mut study, &recipe);
        Self::write_run(tx, &Run::Study(study))?;
        let recipes = recipe.run_recipes(|r| recipe_column(&r))?;
        for job in runs {
            let run_recipe = recipes.of(&job)?;
            Self::insert_run_row(tx, &Run::Job(job), run_recipe, Some(turn))?;
        }
        Ok(())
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
}

/// The columns a run is read from, in [`run_row`]'s order.
const RUN_COLUMNS: &str = "kind, json_set(record, '$.attempts', attempts), result";

/// `kind`, `record` and `result` of a row read with [`RUN_COLUMNS`].
fn run_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<(String, String, Option<String>)> {
    Ok((row.get(0)?, row.get(1)?, row.get(2)?))
}

/// Every run `sql` selects (with [`RUN_COLUMNS`]) under `params`.
fn read_runs(conn: &Connection, sql: &str, params: impl rusqlite::Params) -> StoreResult<Vec<Run>> {
    let mut stmt = conn.prepare(sql).map_err(db_error)?;
    let rows = stmt.query_map(params, run_row).map_err(db_error)?;
    let mut runs = Vec::new();
    for row in rows {
        let (kind, record, result) = row.map_err(db_error)?;
        runs.push(run_of(&kind, &record, result.as_deref())?);
    }
    Ok(runs)
}

/// The jobs among `runs` (a study's runs, the running ones).
fn jobs_of(runs: Vec<Run>) -> Vec<Job> {
    runs.into_iter().filter_map(Run::into_job).collect()
}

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
    fn insert_run(&self, run: &Run, recipe: &Recipe, key: Option<&KeyRecord>) -> StoreResult<()> {
        recipe.check_fits(run)?;
        let recipe = recipe_column(recipe)?;
        self.write(|tx| {
            Self::insert_run_row(tx, run, &recipe, None)?;
            if let Some(key) = key {
                keep_key(tx, key, &run.id().to_string())?;
            }
            Ok(())
        })
    }

    fn run(&self, id: RunId) -> StoreResult<Option<Run>> {
        Self::read_run(&self.reader(), id)
    }

    fn recipe(&self, id: RunId) -> StoreResult<Option<Recipe>> {
        Self::read_recipe(&self.reader(), id)
    }

    fn update_run(
        &self,
        id: RunId,
        change: &mut (dyn FnMut(&mut Run) + Send),
    ) -> StoreResult<Option<Run>> {
        self.write(|tx| {
            let Some(before) = Self::read_run(tx, id)? else {
                return Ok(None);
            };
            let mut run = before.clone();
            change(&mut run);
            check_same_run(&before, &run)?;
            Self::write_run(tx, &run)?;
            Ok(Some(run))
        })
    }

    fn remove_run(&self, id: RunId) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute(
                "DELETE FROM runs WHERE id = ?1 OR study = ?1",
                [id.to_string()],
            )
            .map_err(db_error)?;
            Ok(())
        })
    }

    fn list_runs(
        &self,
        kind: RunKind,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Run>> {
        let upper = cursor.map_or(i64::MAX, |c| c.min(i64::MAX as u64) as i64);
        let conn = self.reader();
        // One row more than `limit` tells whether another page follows.
        let mut stmt = conn
            .prepare(
                "SELECT seq, kind, json_set(record, '$.attempts', attempts) FROM runs
                 WHERE kind = ?1 AND seq < ?2 AND (?3 IS NULL OR status = ?3)
                     AND (?4 IS NULL OR owner = ?4)
                 ORDER BY seq DESC LIMIT ?5",
            )
            .map_err(db_error)?;
        let rows = stmt
            .query_map(
                params![
                    kind.as_str(),
                    upper,
                    status.map(status_name),
                    owner.map(Owner::as_str),
                    (limit as i64).saturating_add(1)
                ],
                |row| {
                    Ok((
                        row.get::<_, i64>(0)?,
                        row.get::<_, String>(1)?,
                        row.get::<_, String>(2)?,
                    ))
                },
            )
            .map_err(db_error)?;
        let mut items = Vec::new();
        for row in rows {
            let (seq, kind, record) = row.map_err(db_error)?;
            items.push((seq, run_of(&kind, &record, None)?));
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

    fn running_jobs(&self) -> StoreResult<Vec<Job>> {
        read_runs(
            &self.reader(),
            "SELECT kind, json_set(record, '$.attempts', attempts), NULL FROM runs
             WHERE status = 'running' AND kind != 'study' ORDER BY seq",
            [],
        )
        .map(jobs_of)
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        self.write(|tx| loop {
            let oldest: Option<(String, String)> = tx
                .query_row(
                    "SELECT kind, id FROM runs WHERE status = 'queued'
                     ORDER BY turn, seq LIMIT 1",
                    [],
                    |row| Ok((row.get(0)?, row.get(1)?)),
                )
                .optional()
                .map_err(db_error)?;
            let Some((kind, id)) = oldest else {
                return Ok(None);
            };
            if kind == RunKind::Study.as_str() {
                Self::fan_out(tx, parse_id("a study", &id)?)?;
                continue;
            }
            let id = RunId::Job(parse_id("a job", &id)?);
            let (Some(Run::Job(mut job)), Some(Recipe::Job(recipe))) =
                (Self::read_run(tx, id)?, Self::read_recipe(tx, id)?)
            else {
                return Ok(None);
            };
            job.run.claim(lease);
            Self::write_run(tx, &Run::Job(job.clone()))?;
            return Ok(Some(Claimed { job, recipe }));
        })
    }

    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize> {
        self.reader()
            .query_row(
                "SELECT count(*) FROM runs
                 WHERE status = 'queued' AND kind != 'study_run' AND (?1 IS NULL OR owner = ?1)",
                [owner.map(Owner::as_str)],
                |row| row.get::<_, i64>(0),
            )
            .map(|n| n as usize)
            .map_err(db_error)
    }

    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>> {
        self.write(|tx| {
            let runs = read_runs(
                tx,
                &format!(
                    "SELECT {RUN_COLUMNS} FROM runs WHERE study = ?1
                     AND status IN ('queued', 'running') ORDER BY seq"
                ),
                [study.to_string()],
            )?;
            let mut running = Vec::new();
            for mut job in jobs_of(runs) {
                if cancel_run(&mut job) {
                    if job.run.status == JobStatus::Running {
                        running.push(job.id);
                    }
                    Self::write_run(tx, &Run::Job(job))?;
                }
            }
            Ok(running)
        })
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        self.reader()
            .query_row(
                "SELECT count(*) FROM runs WHERE status = 'queued' AND kind = 'study_run'",
                [],
                |row| row.get::<_, i64>(0),
            )
            .map(|n| n as usize)
            .map_err(db_error)
    }

    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>> {
        let mut runs = jobs_of(read_runs(
            &self.reader(),
            "SELECT kind, json_set(record, '$.attempts', attempts), CASE WHEN ?2 THEN result END
             FROM runs WHERE study = ?1 ORDER BY seq",
            params![study.to_string(), results],
        )?);
        runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
        Ok(runs)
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
                    "SELECT id FROM runs
                     WHERE terrain = ?1 AND status IN ('queued', 'running') AND kind != 'study_run'
                     ORDER BY kind = 'study', seq LIMIT 1",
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
            if let Some(before) = &retention.finished_before {
                forgotten += tx
                    .execute(
                        "DELETE FROM runs WHERE finished_at IS NOT NULL
                             AND finished_at < ?1 AND kind != 'study_run'",
                        [before],
                    )
                    .map_err(db_error)?;
            }
            // `keep` of each kind: the newest finished plan jobs and studies.
            for kind in [RunKind::Plan, RunKind::Study] {
                forgotten += tx
                    .execute(
                        "DELETE FROM runs WHERE seq IN (
                             SELECT seq FROM runs WHERE finished_at IS NOT NULL AND kind = ?2
                             ORDER BY seq DESC LIMIT -1 OFFSET ?1)",
                        params![retention.keep as i64, kind.as_str()],
                    )
                    .map_err(db_error)?;
            }
            tx.execute(
                "DELETE FROM runs WHERE study IS NOT NULL
                     AND study NOT IN (SELECT id FROM runs WHERE kind = 'study')",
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
                "DELETE FROM idempotency_keys WHERE resource NOT IN (SELECT id FROM runs);",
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
