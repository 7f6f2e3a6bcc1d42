//! The shared store: a PostgreSQL database (`--store postgres`).
//!
//! The tables are the SQLite store's (see `migrations/0001_initial.sql`):
//! records, results and recipes as JSON text beside the indexed columns
//! the queries filter on, terrain heights as little-endian `f32` bytes
//! that only [`Store::terrain_grid`] reads. Nothing is cached in memory
//! but the built-in terrains this process registered (they come from the
//! code), so several processes on one database see the same rows.
//!
//! Atomicity: every change is one transaction. `update_job` and
//! `update_study` lock the row (`SELECT … FOR UPDATE`) while the closure
//! runs; an upload locks the terrains table against other writers while
//! it checks the quota and inserts, so concurrent uploads from several
//! processes cannot overshoot it; a terrain is deleted in the transaction
//! that finds no queued or running job or study over it.
//!
//! Connections come from a bounded r2d2 pool of the synchronous `postgres`
//! client, each with a connect timeout and a statement timeout. That
//! client must not block inside a tokio runtime, so [`off_runtime`] moves
//! the work to a thread of its own when called from async code.

pub(super) mod error;
pub(super) mod off_runtime;
pub(super) mod schema;
mod url;

pub use url::{BadDatabaseUrl, DatabaseUrl};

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
use crate::planning::{PlanResult, StudyReport};
use crate::terrain::GeoFrame;
use crate::terrain::{Terrain, TerrainInfo};
use error::{db_error, pool_error};
use off_runtime::{off_runtime, DropOffRuntime};
use postgres::types::FromSql;
use postgres::{Client, GenericClient, NoTls, Row, Transaction};
use r2d2_postgres::PostgresConnectionManager;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::Duration;

type Pool = r2d2::Pool<PostgresConnectionManager<NoTls>>;

/// Connections the pool opens at most (`--database-pool-size`).
pub const DEFAULT_POOL_SIZE: u32 = 8;
/// How long connecting, or waiting for a free pooled connection, may take.
pub const DEFAULT_CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// The longest one statement may run (writing a 16 MB terrain takes well
/// under a second); a transaction left idle is ended after twice that.
pub const DEFAULT_STATEMENT_TIMEOUT: Duration = Duration::from_secs(30);
/// How long a readiness probe waits for `SELECT 1`.
const READY_TIMEOUT: Duration = Duration::from_secs(2);

/// How the store connects: the bounds on its connections.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PgOptions {
    pub pool_size: u32,
    pub connect_timeout: Duration,
    pub statement_timeout: Duration,
}

impl Default for PgOptions {
    fn default() -> Self {
        PgOptions {
            pool_size: DEFAULT_POOL_SIZE,
            connect_timeout: DEFAULT_CONNECT_TIMEOUT,
            statement_timeout: DEFAULT_STATEMENT_TIMEOUT,
        }
    }
}

/// Logs why a pooled connection could not be made (r2d2 keeps only the
/// driver's short message, which omits the cause).
#[derive(Debug)]
struct LogConnectErrors;

impl r2d2::HandleError<postgres::Error> for LogConnectErrors {
    fn handle_error(&self, e: postgres::Error) {
        tracing::warn!(error = %error::describe(&e), "cannot connect to PostgreSQL");
    }
}

/// An uploaded terrain's metadata as stored beside its heights: everything
/// a listing shows, so listings never read the heights.
#[derive(Serialize, Deserialize)]
struct TerrainMeta {
    info: TerrainInfo,
    #[serde(default)]
    geo: Option<GeoFrame>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    owner: Option<Owner>,
}

/// A built-in terrain this process registered, with its grid.
struct Builtin {
    record: TerrainRecord,
    grid: Arc<Terrain>,
}

pub struct PgStore {
    pool: DropOffRuntime<Pool>,
    /// How to open a connection of its own (the queue listener's).
    session: postgres::Config,
    /// Set when the store is dropped: the queue listener ends.
    closed: Arc<std::sync::atomic::AtomicBool>,
    url: DatabaseUrl,
    options: PgOptions,
    builtins: RwLock<HashMap<TerrainId, Builtin>>,
}

impl Drop for PgStore {
    fn drop(&mut self) {
        self.closed
            .store(true, std::sync::atomic::Ordering::Release);
    }
}

impl std::fmt::Debug for PgStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PgStore")
            .field("database", &self.url)
            .field("pool_size", &self.options.pool_size)
            .finish()
    }
}

/// Column `i` of `row` (a type mismatch is an error, not a panic).
fn get<'a, T: FromSql<'a>>(row: &'a Row, i: usize) -> StoreResult<T> {
    row.try_get(i).map_err(db_error)
}

/// A timestamp column (RFC 3339 text, as [`Timestamp`] writes it).
fn instant(row: &Row, i: usize) -> StoreResult<Timestamp> {
    let text: &str = get(row, i)?;
    text.parse()
        .map_err(|e| StoreError::permanent(format!("cannot read a time from the store: {e}")))
}

/// A sequence number or a count (never negative).
fn unsigned(row: &Row, i: usize) -> StoreResult<u64> {
    get::<i64>(row, i).map(|n| n.max(0) as u64)
}

/// The `LIMIT` that reads one row more than `limit`, to know whether
/// another page follows.
fn page_limit(limit: usize) -> i64 {
    i64::try_from(limit).unwrap_or(i64::MAX).saturating_add(1)
}

/// The exclusive upper bound of a page's sequence numbers.
fn page_upper(cursor: Option<u64>) -> i64 {
    cursor.map_or(i64::MAX, |c| c.min(i64::MAX as u64) as i64)
}

/// Makes a page of `(seq, item)` rows read with [`page_limit`].
fn to_page<T>(mut items: Vec<(u64, T)>, limit: usize) -> Page<T> {
    let more = items.len() > limit;
    items.truncate(limit);
    Page {
        next_cursor: if more {
            items.last().map(|(seq, _)| seq.to_string())
        } else {
            None
        },
        items: items.into_iter().map(|(_, item)| item).collect(),
    }
}

/// One page of `sql` (`seq, record` rows, newest first, with parameters
/// `$1` the cursor, `$2` the status or NULL, `$3` the row limit, `$4` the
/// owner or NULL).
fn read_page<T: DeserializeOwned>(
    client: &mut Client,
    sql: &str,
    what: &str,
    status: Option<JobStatus>,
    owner: Option<&Owner>,
    cursor: Option<u64>,
    limit: usize,
) -> StoreResult<Page<T>> {
    let rows = client
        .query(
            sql,
            &[
                &page_upper(cursor),
                &status.map(status_name),
                &page_limit(limit),
                &owner.map(Owner::as_str),
            ],
        )
        .map_err(db_error)?;
    let mut items = Vec::with_capacity(rows.len());
    for row in &rows {
        items.push((unsigned(row, 0)?, from_json::<T>(what, get(row, 1)?)?));
    }
    Ok(to_page(items, limit))
}

/// Takes the next number of `sequence` (never reused, even when the
/// transaction that took it rolls back).
fn next_seq(tx: &mut Transaction<'_>, sequence: &'static str) -> StoreResult<u64> {
    let row = tx
        .query_one(&format!("SELECT nextval('{sequence}')"), &[])
        .map_err(db_error)?;
    unsigned(&row, 0)
}

/// Keeps `key` as the key of `resource` (replacing an expired use).
fn keep_key(tx: &mut Transaction<'_>, key: &KeyRecord, resource: &str) -> StoreResult<()> {
    // A use another replica commits meanwhile is waited for (the unique
    // index), then kept: the WHERE sees its created_at, not `replaces`.
    let kept = tx
        .execute(
            "INSERT INTO idempotency_keys (scope, key, fingerprint, resource, created_at)
             VALUES ($1, $2, $3, $4, $5)
             ON CONFLICT (scope, key) DO UPDATE SET fingerprint = EXCLUDED.fingerprint,
                 resource = EXCLUDED.resource, created_at = EXCLUDED.created_at
             WHERE idempotency_keys.created_at IS NOT DISTINCT FROM $6",
            &[
                &key.scope.as_str(),
                &key.key,
                &key.fingerprint,
                &resource,
                &key.created_at.to_string(),
                &key.replaces.map(|at| at.to_string()),
            ],
        )
        .map_err(db_error)?;
    if kept == 0 {
        return Err(StoreError::key_taken(key));
    }
    Ok(())
}

/// A job as stored: its record with its result. `lock` takes the row
/// lock until the transaction ends.
fn read_job(client: &mut impl GenericClient, id: JobId, lock: bool) -> StoreResult<Option<Job>> {
    let sql = if lock {
        "SELECT record, result FROM jobs WHERE id = $1 FOR UPDATE"
    } else {
        "SELECT record, result FROM jobs WHERE id = $1"
    };
    let Some(row) = client
        .query_opt(sql, &[&id.to_string()])
        .map_err(db_error)?
    else {
        return Ok(None);
    };
    job_of(&row).map(Some)
}

/// A job from a row of its record and its result column.
fn job_of(row: &Row) -> StoreResult<Job> {
    let mut job: Job = from_json("a job", get(row, 0)?)?;
    if let Some(result) = get::<Option<&str>>(row, 1)? {
        job.result = Some(from_json::<PlanResult>("a job's result", result)?);
    }
    Ok(job)
}

/// [`read_job`] for a study.
fn read_study(
    client: &mut impl GenericClient,
    id: StudyId,
    lock: bool,
) -> StoreResult<Option<Study>> {
    let sql = if lock {
        "SELECT record, result FROM studies WHERE id = $1 FOR UPDATE"
    } else {
        "SELECT record, result FROM studies WHERE id = $1"
    };
    let Some(row) = client
        .query_opt(sql, &[&id.to_string()])
        .map_err(db_error)?
    else {
        return Ok(None);
    };
    let mut study: Study = from_json("a study", get(&row, 0)?)?;
    if let Some(result) = get::<Option<&str>>(&row, 1)? {
        study.result = Some(from_json::<StudyReport>("a study's table", result)?);
    }
    Ok(Some(study))
}

/// Writes a job's columns back (the record without its result, which has
/// a column of its own).
fn write_job(tx: &mut Transaction<'_>, job: &Job) -> StoreResult<()> {
    let record = to_json(&job.summary())?;
    let result = job.result.as_ref().map(to_json).transpose()?;
    tx.execute(
        "UPDATE jobs SET status = $2, finished_at = $3, record = $4, result = $5 WHERE id = $1",
        &[
            &job.id.to_string(),
            &status_name(job.run.status),
            &finished_at(&job.run),
            &record,
            &result,
        ],
    )
    .map_err(db_error)?;
    Ok(())
}

/// Stores a new job (its recipe as JSON) after every row so far.
fn insert_job_row(tx: &mut Transaction<'_>, job: &Job, recipe: &str) -> StoreResult<()> {
    let seq = next_seq(tx, "job_numbers")?;
    tx.execute(
        "INSERT INTO jobs
         (seq, id, status, terrain, finished_at, record, result, recipe, owner, study)
         VALUES ($1, $2, $3, $4, NULL, '{}', NULL, $5, $6, $7)",
        &[
            &seq_param(seq),
            &job.id.to_string(),
            &status_name(job.run.status),
            &job.run.terrain.to_string(),
            &recipe,
            &job.run.owner.as_ref().map(Owner::as_str),
            &job.study_run.map(|r| r.study.to_string()),
        ],
    )
    .map_err(db_error)?;
    write_job(tx, job)
}

/// Starts a queued study (its row locked by [`oldest_queued`]) and queues
/// the jobs of its runs ([`fan_out`]).
fn fan_out_study(tx: &mut Transaction<'_>, queued: &QueuedRow) -> StoreResult<()> {
    let mut study: Study = from_json("a study", &queued.record)?;
    let recipe: StudyRecipe = from_json("a study's recipe", &queued.recipe)?;
    let runs = fan_out(&mut study, &recipe);
    write_study(tx, &study)?;
    let run_recipe = to_json(&JobRecipe {
        scenario: recipe.scenario,
    })?;
    for job in &runs {
        insert_job_row(tx, job, &run_recipe)?;
    }
    Ok(())
}

/// [`write_job`] for a study.
fn write_study(tx: &mut Transaction<'_>, study: &Study) -> StoreResult<()> {
    let record = to_json(&study.summary())?;
    let result = study.result.as_ref().map(to_json).transpose()?;
    tx.execute(
        "UPDATE studies SET status = $2, finished_at = $3, record = $4, result = $5
         WHERE id = $1",
        &[
            &study.id.to_string(),
            &status_name(study.run.status),
            &finished_at(&study.run),
            &record,
            &result,
        ],
    )
    .map_err(db_error)?;
    Ok(())
}

/// A queued row, locked until the transaction ends.
struct QueuedRow {
    created_at: Timestamp,
    record: String,
    recipe: String,
}

/// The oldest queued row of `table` no other transaction has locked.
fn oldest_queued(tx: &mut Transaction<'_>, table: &str) -> StoreResult<Option<QueuedRow>> {
    let Some(row) = tx
        .query_opt(
            &format!(
                "SELECT record, recipe FROM {table} WHERE status = 'queued'
                 ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED"
            ),
            &[],
        )
        .map_err(db_error)?
    else {
        return Ok(None);
    };
    let record: String = get(&row, 0)?;
    #[derive(serde::Deserialize)]
    struct Created {
        created_at: Timestamp,
    }
    let created: Created = from_json("a queued run", &record)?;
    Ok(Some(QueuedRow {
        created_at: created.created_at,
        record,
        recipe: get(&row, 1)?,
    }))
}

/// The channel a transaction that leaves a run queued notifies, so idle
/// replicas claim it at once instead of at their next look.
const QUEUE_CHANNEL: &str = "ridgeline_queue";

/// The advisory lock key of retention ("RIDGERET"): one replica prunes.
const RETENTION_LOCK: i64 = 0x5249_4447_4552_4554;

/// An uploaded terrain's record from its columns.
fn user_terrain(id: &str, created_at: Timestamp, meta: &str) -> StoreResult<TerrainRecord> {
    let meta: TerrainMeta = from_json("a terrain", meta)?;
    Ok(TerrainRecord {
        id: parse_id("a terrain", id)?,
        builtin: false,
        created_at,
        info: meta.info,
        geo: meta.geo,
        owner: meta.owner,
    })
}

/// Queued and running rows of `table` with their recipes, oldest first.
fn unfinished<T: DeserializeOwned, R: DeserializeOwned>(
    client: &mut Client,
    table: &str,
    what: &str,
) -> StoreResult<Vec<(T, R)>> {
    let rows = client
        .query(
            &format!(
                "SELECT record, recipe FROM {table}
                 WHERE status IN ('queued', 'running') ORDER BY seq"
            ),
            &[],
        )
        .map_err(db_error)?;
    let mut out = Vec::with_capacity(rows.len());
    for row in &rows {
        out.push((
            from_json(what, get(row, 0)?)?,
            from_json(what, get(row, 1)?)?,
        ));
    }
    Ok(out)
}

impl PgStore {
    /// Connects to the database at `url`, brings its schema up to
    /// [`schema::SCHEMA_VERSION`] and keeps a pool of at most
    /// `options.pool_size` connections.
    pub fn open(url: &DatabaseUrl, options: &PgOptions) -> StoreResult<PgStore> {
        let mut config = url.config().clone();
        config.connect_timeout(options.connect_timeout);
        // A server that stops answering mid-statement is given up on too.
        config.tcp_user_timeout(options.statement_timeout + options.connect_timeout);
        let statement_ms = options.statement_timeout.as_millis();
        let ours = format!(
            "-c statement_timeout={statement_ms} -c idle_in_transaction_session_timeout={}",
            statement_ms.saturating_mul(2)
        );
        // Options the URL names come after ours, so they win.
        let server_options = match config.get_options() {
            Some(theirs) if !theirs.trim().is_empty() => format!("{ours} {theirs}"),
            _ => ours,
        };
        config.options(&server_options);
        if config.get_application_name().is_none() {
            config.application_name("ridgeline");
        }
        // Connections open on demand (none at start), up to the bound;
        // r2d2 checks each one as it is handed out.
        let pool = r2d2::Pool::builder()
            .max_size(options.pool_size.max(1))
            .min_idle(Some(0))
            .connection_timeout(options.connect_timeout.max(Duration::from_millis(1)))
            .error_handler(Box::new(LogConnectErrors))
            .build_unchecked(PostgresConnectionManager::new(config.clone(), NoTls));
        let store = PgStore {
            pool: DropOffRuntime::new(pool),
            session: config,
            closed: Arc::default(),
            url: url.clone(),
            options: *options,
            builtins: RwLock::default(),
        };
        store.client(schema::migrate)?;
        Ok(store)
    }

    // A panic while holding the lock leaves plain data behind, still usable.
    fn builtins(&self) -> RwLockReadGuard<'_, HashMap<TerrainId, Builtin>> {
        self.builtins.read().unwrap_or_else(PoisonError::into_inner)
    }

    fn builtins_mut(&self) -> RwLockWriteGuard<'_, HashMap<TerrainId, Builtin>> {
        self.builtins
            .write()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Runs `work` on a pooled connection, off any tokio runtime.
    fn client<T: Send>(
        &self,
        work: impl FnOnce(&mut Client) -> StoreResult<T> + Send,
    ) -> StoreResult<T> {
        let pool = self.pool.get()?;
        off_runtime(|| {
            let mut conn = pool.get().map_err(pool_error)?;
            work(&mut conn)
        })
    }

    /// Runs `work` in one transaction (committed when it returns `Ok`).
    fn write<T: Send>(
        &self,
        work: impl FnOnce(&mut Transaction<'_>) -> StoreResult<T> + Send,
    ) -> StoreResult<T> {
        self.client(|client| {
            let mut tx = client.transaction().map_err(db_error)?;
            let value = work(&mut tx)?;
            tx.commit().map_err(db_error)?;
            Ok(value)
        })
    }

    /// Tells the replicas' queue listeners that a run waits: after the
    /// commit and on its own, since a NOTIFY in a transaction holds a
    /// cluster-wide lock through that transaction's commit. Best effort:
    /// the replicas also poll.
    fn notify_queued(&self) {
        let sent = self.client(|client| {
            client
                .batch_execute(&format!("NOTIFY {QUEUE_CHANNEL}"))
                .map_err(db_error)
        });
        if let Err(e) = sent {
            tracing::debug!(error = %e, "cannot notify the queue listeners");
        }
    }

    /// Decodes an uploaded terrain's heights.
    fn decode_terrain(&self, id: &TerrainId) -> StoreResult<Option<Terrain>> {
        let row = self.client(|client| {
            client
                .query_opt(
                    "SELECT meta, heights FROM terrains WHERE id = $1 AND NOT builtin",
                    &[&id.to_string()],
                )
                .map_err(db_error)
        })?;
        let Some(row) = row else {
            return Ok(None);
        };
        let meta: TerrainMeta = from_json("a terrain", get(&row, 0)?)?;
        let heights: Option<&[u8]> = get(&row, 1)?;
        let info = &meta.info;
        let grid = Terrain::new(
            info.name.clone(),
            info.cols,
            info.rows,
            info.cell_size,
            info.origin,
            heights_of(heights.unwrap_or_default()),
        )
        .map_err(|e| StoreError::permanent(format!("{id} in the store: {e}")))?
        .with_filled_cells(info.filled_cells);
        Ok(Some(grid))
    }
}

impl Store for PgStore {
    fn insert_job(
        &self,
        build: &mut (dyn FnMut(JobId) -> Job + Send),
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job> {
        let recipe = to_json(recipe)?;
        let made = self.write(|tx| {
            let job = build(JobId::fresh());
            insert_job_row(tx, &job, &recipe)?;
            if let Some(key) = key {
                keep_key(tx, key, &job.id.to_string())?;
            }
            Ok(job)
        })?;
        self.notify_queued();
        Ok(made)
    }

    fn job(&self, id: JobId) -> StoreResult<Option<Job>> {
        self.client(|client| read_job(client, id, false))
    }

    fn job_recipe(&self, id: JobId) -> StoreResult<Option<JobRecipe>> {
        self.client(|client| {
            let row = client
                .query_opt("SELECT recipe FROM jobs WHERE id = $1", &[&id.to_string()])
                .map_err(db_error)?;
            row.map(|row| from_json("a job's recipe", get(&row, 0)?))
                .transpose()
        })
    }

    fn remove_job(&self, id: JobId) -> StoreResult<()> {
        self.client(|client| {
            client
                .execute("DELETE FROM jobs WHERE id = $1", &[&id.to_string()])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_job(
        &self,
        id: JobId,
        change: &mut (dyn FnMut(&mut Job) + Send),
    ) -> StoreResult<Option<Job>> {
        let changed = self.write(|tx| {
            let Some(mut job) = read_job(tx, id, true)? else {
                return Ok(None);
            };
            change(&mut job);
            write_job(tx, &job)?;
            Ok(Some(job))
        })?;
        if changed
            .as_ref()
            .is_some_and(|r| r.run.status == JobStatus::Queued)
        {
            self.notify_queued();
        }
        Ok(changed)
    }

    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>> {
        self.client(|client| {
            read_page(
                client,
                "SELECT seq, record FROM jobs
                 WHERE seq < $1 AND ($2::text IS NULL OR status = $2)
                     AND ($4::text IS NULL OR owner = $4) AND study IS NULL
                 ORDER BY seq DESC LIMIT $3",
                "a job",
                status,
                owner,
                cursor,
                limit,
            )
        })
    }

    fn running_jobs(&self) -> StoreResult<Vec<Job>> {
        self.client(|client| {
            let rows = client
                .query(
                    "SELECT record FROM jobs WHERE status = 'running' ORDER BY seq",
                    &[],
                )
                .map_err(db_error)?;
            rows.iter()
                .map(|row| from_json("a job", get(row, 0)?))
                .collect()
        })
    }

    fn unfinished_jobs(&self) -> StoreResult<Vec<(Job, JobRecipe)>> {
        self.client(|client| unfinished(client, "jobs", "a job"))
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        let mut fanned_out = false;
        let claimed = self.write(|tx| loop {
            // Rows another replica is claiming are skipped, not waited for.
            let job = oldest_queued(tx, "jobs")?;
            match (job, oldest_queued(tx, "studies")?) {
                (j, Some(s)) if j.as_ref().is_none_or(|j| s.created_at < j.created_at) => {
                    fan_out_study(tx, &s)?;
                    fanned_out = true;
                }
                (Some(j), _) => {
                    let mut job: Job = from_json("a job", &j.record)?;
                    job.run.claim(lease);
                    write_job(tx, &job)?;
                    let recipe = from_json("a job's recipe", &j.recipe)?;
                    return Ok(Some(Claimed { job, recipe }));
                }
                (None, _) => return Ok(None),
            }
        })?;
        // The other replicas may claim the study's other runs at once.
        if fanned_out {
            self.notify_queued();
        }
        Ok(claimed)
    }

    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize> {
        self.client(|client| {
            let row = client
                .query_one(
                    "SELECT (SELECT count(*) FROM jobs
                             WHERE status = 'queued' AND study IS NULL
                                 AND ($1::text IS NULL OR owner = $1))
                          + (SELECT count(*) FROM studies
                             WHERE status = 'queued' AND ($1::text IS NULL OR owner = $1))",
                    &[&owner.map(Owner::as_str)],
                )
                .map_err(db_error)?;
            Ok(unsigned(&row, 0)? as usize)
        })
    }

    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>> {
        self.write(|tx| {
            let rows = tx
                .query(
                    "SELECT record, result FROM jobs WHERE study = $1
                     AND status IN ('queued', 'running') ORDER BY seq FOR UPDATE",
                    &[&study.to_string()],
                )
                .map_err(db_error)?;
            let mut running = Vec::new();
            for row in &rows {
                let mut job = job_of(row)?;
                if cancel_run(&mut job) {
                    write_job(tx, &job)?;
                    if job.run.status == JobStatus::Running {
                        running.push(job.id);
                    }
                }
            }
            Ok(running)
        })
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        self.client(|client| {
            let row = client
                .query_one(
                    "SELECT count(*) FROM jobs WHERE status = 'queued' AND study IS NOT NULL",
                    &[],
                )
                .map_err(db_error)?;
            Ok(unsigned(&row, 0)? as usize)
        })
    }

    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>> {
        self.client(|client| {
            let rows = client
                .query(
                    "SELECT record, CASE WHEN $2 THEN result END FROM jobs
                     WHERE study = $1 ORDER BY seq",
                    &[&study.to_string(), &results],
                )
                .map_err(db_error)?;
            let mut runs = rows.iter().map(job_of).collect::<StoreResult<Vec<Job>>>()?;
            runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
            Ok(runs)
        })
    }

    fn insert_study(
        &self,
        build: &mut (dyn FnMut(StudyId) -> Study + Send),
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study> {
        let recipe = to_json(recipe)?;
        let made = self.write(|tx| {
            let seq = next_seq(tx, "study_numbers")?;
            let study = build(StudyId::fresh());
            let id = study.id.to_string();
            tx.execute(
                "INSERT INTO studies
                 (seq, id, status, terrain, finished_at, record, result, recipe, owner)
                 VALUES ($1, $2, $3, $4, NULL, '{}', NULL, $5, $6)",
                &[
                    &seq_param(seq),
                    &id,
                    &status_name(study.run.status),
                    &study.run.terrain.to_string(),
                    &recipe,
                    &study.run.owner.as_ref().map(Owner::as_str),
                ],
            )
            .map_err(db_error)?;
            write_study(tx, &study)?;
            if let Some(key) = key {
                keep_key(tx, key, &id)?;
            }
            Ok(study)
        })?;
        self.notify_queued();
        Ok(made)
    }

    fn study(&self, id: StudyId) -> StoreResult<Option<Study>> {
        self.client(|client| read_study(client, id, false))
    }

    fn list_studies(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>> {
        self.client(|client| {
            read_page(
                client,
                "SELECT seq, record FROM studies
                 WHERE seq < $1 AND ($2::text IS NULL OR status = $2)
                     AND ($4::text IS NULL OR owner = $4)
                 ORDER BY seq DESC LIMIT $3",
                "a study",
                status,
                owner,
                cursor,
                limit,
            )
        })
    }

    fn remove_study(&self, id: StudyId) -> StoreResult<()> {
        self.write(|tx| {
            tx.execute("DELETE FROM studies WHERE id = $1", &[&id.to_string()])
                .map_err(db_error)?;
            tx.execute("DELETE FROM jobs WHERE study = $1", &[&id.to_string()])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn update_study(
        &self,
        id: StudyId,
        change: &mut (dyn FnMut(&mut Study) + Send),
    ) -> StoreResult<Option<Study>> {
        let changed = self.write(|tx| {
            let Some(mut study) = read_study(tx, id, true)? else {
                return Ok(None);
            };
            change(&mut study);
            write_study(tx, &study)?;
            Ok(Some(study))
        })?;
        if changed
            .as_ref()
            .is_some_and(|r| r.run.status == JobStatus::Queued)
        {
            self.notify_queued();
        }
        Ok(changed)
    }

    fn unfinished_studies(&self) -> StoreResult<Vec<(Study, StudyRecipe)>> {
        self.client(|client| unfinished(client, "studies", "a study"))
    }

    fn study_recipe(&self, id: StudyId) -> StoreResult<Option<StudyRecipe>> {
        self.client(|client| {
            let row = client
                .query_opt(
                    "SELECT recipe FROM studies WHERE id = $1",
                    &[&id.to_string()],
                )
                .map_err(db_error)?;
            row.map(|row| from_json("a study's recipe", get(&row, 0)?))
                .transpose()
        })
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
        let bytes = heights.len() as u64;
        self.write(|tx| {
            // Every writer of terrains, in every process, waits here (reads
            // do not), so the quota is checked against what is committed.
            tx.batch_execute("LOCK TABLE terrains IN SHARE ROW EXCLUSIVE MODE")
                .map_err(db_error)?;
            let row = tx
                .query_one(
                    "SELECT count(*), coalesce(sum(bytes), 0)::bigint FROM terrains
                     WHERE NOT builtin",
                    &[],
                )
                .map_err(db_error)?;
            let usage = TerrainUsage {
                count: unsigned(&row, 0)? as usize,
                bytes: unsigned(&row, 1)?,
            };
            let owned = match &new.owner {
                Some(owner) => {
                    let row = tx
                        .query_one(
                            "SELECT count(*), coalesce(sum(bytes), 0)::bigint FROM terrains
                             WHERE NOT builtin AND owner = $1",
                            &[&owner.as_str()],
                        )
                        .map_err(db_error)?;
                    Some(TerrainUsage {
                        count: unsigned(&row, 0)? as usize,
                        bytes: unsigned(&row, 1)?,
                    })
                }
                None => None,
            };
            if let Some(full) = quota.refuses(usage, owned, bytes) {
                return Ok(Err(full));
            }
            let seq = next_seq(tx, "terrain_numbers")?;
            let record = TerrainRecord {
                id: TerrainId::fresh(),
                builtin: false,
                created_at: new.created_at,
                info: info.clone(),
                geo: new.geo.clone(),
                owner: new.owner.clone(),
            };
            tx.execute(
                "INSERT INTO terrains (seq, id, builtin, created_at, meta, heights, bytes, owner)
                 VALUES ($1, $2, false, $3, $4, $5, $6, $7)",
                &[
                    &seq_param(seq),
                    &record.id.to_string(),
                    &record.created_at.to_string(),
                    &meta,
                    &heights,
                    &seq_param(bytes),
                    &record.owner.as_ref().map(Owner::as_str),
                ],
            )
            .map_err(db_error)?;
            Ok(Ok(record))
        })?
    }

    fn put_builtin_terrain(&self, record: &TerrainRecord, grid: Arc<Terrain>) -> StoreResult<()> {
        let id = record.id.to_string();
        self.write(|tx| {
            // A built-in registered again keeps its place.
            let known = tx
                .query_opt("SELECT seq FROM terrains WHERE id = $1", &[&id])
                .map_err(db_error)?;
            if known.is_none() {
                // Two servers starting together: the second keeps the first's row.
                tx.execute(
                    "INSERT INTO terrains (seq, id, builtin, created_at, meta, heights)
                     VALUES (nextval('terrain_numbers'), $1, true, $2, '{}', NULL)
                     ON CONFLICT (id) DO NOTHING",
                    &[&id, &record.created_at.to_string()],
                )
                .map_err(db_error)?;
            }
            Ok(())
        })?;
        self.builtins_mut().insert(
            record.id.clone(),
            Builtin {
                record: record.clone(),
                grid,
            },
        );
        Ok(())
    }

    fn terrain(&self, id: &TerrainId) -> StoreResult<Option<TerrainRecord>> {
        if let TerrainId::Builtin(_) = id {
            return Ok(self.builtins().get(id).map(|b| b.record.clone()));
        }
        let name = id.to_string();
        self.client(|client| {
            let row = client
                .query_opt(
                    "SELECT created_at, meta FROM terrains WHERE id = $1 AND NOT builtin",
                    &[&name],
                )
                .map_err(db_error)?;
            row.map(|row| user_terrain(&name, instant(&row, 0)?, get(&row, 1)?))
                .transpose()
        })
    }

    fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>> {
        match id {
            TerrainId::Builtin(_) => Ok(self.builtins().get(id).map(|b| Arc::clone(&b.grid))),
            TerrainId::User(_) => Ok(self.decode_terrain(id)?.map(Arc::new)),
        }
    }

    fn list_terrains(
        &self,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<TerrainRecord>> {
        // Built-ins show where their rows stand, once this process has them.
        let builtins: HashMap<String, TerrainRecord> = self
            .builtins()
            .iter()
            .map(|(id, b)| (id.to_string(), b.record.clone()))
            .collect();
        let names: Vec<&String> = builtins.keys().collect();
        let rows = self.client(|client| {
            client
                .query(
                    "SELECT seq, id, builtin, created_at, meta FROM terrains
                     WHERE seq < $1
                         AND (builtin OR $4::text IS NULL OR owner = $4)
                         AND (NOT builtin OR id = ANY($2))
                     ORDER BY seq DESC LIMIT $3",
                    &[
                        &page_upper(cursor),
                        &names,
                        &page_limit(limit),
                        &owner.map(Owner::as_str),
                    ],
                )
                .map_err(db_error)
        })?;
        let mut items = Vec::with_capacity(rows.len());
        for row in &rows {
            let seq = unsigned(row, 0)?;
            let record = if get::<bool>(row, 2)? {
                match builtins.get(get::<&str>(row, 1)?) {
                    Some(record) => record.clone(),
                    None => continue,
                }
            } else {
                user_terrain(get(row, 1)?, instant(row, 3)?, get(row, 4)?)?
            };
            items.push((seq, record));
        }
        Ok(to_page(items, limit))
    }

    fn terrain_usage(&self, owner: Option<&Owner>) -> StoreResult<TerrainUsage> {
        self.client(|client| {
            let row = client
                .query_one(
                    "SELECT count(*), coalesce(sum(bytes), 0)::bigint FROM terrains
                     WHERE NOT builtin AND ($1::text IS NULL OR owner = $1)",
                    &[&owner.map(Owner::as_str)],
                )
                .map_err(db_error)?;
            Ok(TerrainUsage {
                count: unsigned(&row, 0)? as usize,
                bytes: unsigned(&row, 1)?,
            })
        })
    }

    fn delete_terrain(&self, id: &TerrainId) -> Result<(), DeleteError> {
        match id {
            TerrainId::Builtin(_) if self.builtins().contains_key(id) => {
                return Err(DeleteError::Builtin)
            }
            TerrainId::Builtin(_) => return Err(DeleteError::NotFound),
            TerrainId::User(_) => {}
        }
        // Terrain columns hold ids in their one spelling, so equal text is
        // the equal id.
        let name = id.to_string();
        self.write(|tx| {
            let found = tx
                .query_opt(
                    "SELECT 1 FROM terrains WHERE id = $1 AND NOT builtin FOR UPDATE",
                    &[&name],
                )
                .map_err(db_error)?;
            if found.is_none() {
                return Ok(Err(DeleteError::NotFound));
            }
            let user = tx
                .query_opt(
                    "SELECT id FROM (
                         SELECT id, seq, 0 AS kind FROM jobs
                         WHERE terrain = $1 AND status IN ('queued', 'running')
                             AND study IS NULL
                         UNION ALL
                         SELECT id, seq, 1 AS kind FROM studies
                         WHERE terrain = $1 AND status IN ('queued', 'running')) AS users
                     ORDER BY kind, seq LIMIT 1",
                    &[&name],
                )
                .map_err(db_error)?;
            if let Some(user) = user {
                return Ok(Err(DeleteError::InUse(get(&user, 0)?)));
            }
            tx.execute("DELETE FROM terrains WHERE id = $1", &[&name])
                .map_err(db_error)?;
            Ok(Ok(()))
        })?
    }

    fn idempotency_key(&self, scope: KeyScope, key: &str) -> StoreResult<Option<KeyRecord>> {
        self.client(|client| {
            let row = client
                .query_opt(
                    "SELECT fingerprint, resource, created_at FROM idempotency_keys
                     WHERE scope = $1 AND key = $2",
                    &[&scope.as_str(), &key],
                )
                .map_err(db_error)?;
            row.map(|row| {
                Ok(KeyRecord {
                    scope,
                    key: key.to_string(),
                    fingerprint: get(&row, 0)?,
                    resource: get(&row, 1)?,
                    created_at: instant(&row, 2)?,
                    replaces: None,
                })
            })
            .transpose()
        })
    }

    fn set_idempotency_key(&self, record: &KeyRecord) -> StoreResult<()> {
        self.write(|tx| keep_key(tx, record, &record.resource))
    }

    fn prune(&self, retention: &Retention) -> StoreResult<usize> {
        let keep = i64::try_from(retention.keep).unwrap_or(i64::MAX);
        self.write(|tx| {
            // One replica at a time; the others find the work done.
            let mine: bool = tx
                .query_one("SELECT pg_try_advisory_xact_lock($1)", &[&RETENTION_LOCK])
                .and_then(|row| row.try_get(0))
                .map_err(db_error)?;
            if !mine {
                return Ok(0);
            }
            let mut forgotten = 0;
            // A study's runs go with their study, not by themselves.
            for (table, counted) in [("jobs", "study IS NULL"), ("studies", "TRUE")] {
                if let Some(before) = retention.finished_before.map(|at| at.to_string()) {
                    forgotten += tx
                        .execute(
                            &format!(
                                "DELETE FROM {table}
                                 WHERE finished_at IS NOT NULL AND finished_at < $1
                                     AND {counted}"
                            ),
                            &[&before],
                        )
                        .map_err(db_error)?;
                }
                forgotten += tx
                    .execute(
                        &format!(
                            "DELETE FROM {table} WHERE seq IN (
                                 SELECT seq FROM {table} WHERE finished_at IS NOT NULL
                                     AND {counted}
                                 ORDER BY seq DESC OFFSET $1)"
                        ),
                        &[&keep],
                    )
                    .map_err(db_error)?;
            }
            tx.execute(
                "DELETE FROM jobs j WHERE j.study IS NOT NULL
                     AND NOT EXISTS (SELECT 1 FROM studies s WHERE s.id = j.study)",
                &[],
            )
            .map_err(db_error)?;
            if let Some(before) = retention.keys_before.map(|at| at.to_string()) {
                tx.execute(
                    "DELETE FROM idempotency_keys WHERE created_at < $1",
                    &[&before],
                )
                .map_err(db_error)?;
            }
            tx.batch_execute(
                "DELETE FROM idempotency_keys k WHERE k.scope = 'jobs'
                     AND NOT EXISTS (SELECT 1 FROM jobs j WHERE j.id = k.resource);
                 DELETE FROM idempotency_keys k WHERE k.scope = 'studies'
                     AND NOT EXISTS (SELECT 1 FROM studies s WHERE s.id = k.resource);",
            )
            .map_err(db_error)?;
            Ok(forgotten as usize)
        })
    }

    fn insert_webhook(&self, webhook: &PendingWebhook) -> StoreResult<()> {
        self.client(|client| {
            client
                .execute(
                    "INSERT INTO webhooks (id, url, event, body, created_at)
                     VALUES ($1, $2, $3, $4, $5) ON CONFLICT (id) DO NOTHING",
                    &[
                        &webhook.id,
                        &webhook.url,
                        &webhook.event,
                        &webhook.body,
                        &webhook.created_at.to_string(),
                    ],
                )
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn remove_webhook(&self, id: &str) -> StoreResult<()> {
        self.client(|client| {
            client
                .execute("DELETE FROM webhooks WHERE id = $1", &[&id])
                .map_err(db_error)?;
            Ok(())
        })
    }

    fn claim_webhooks(&self, lease: &Lease, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let limit = i64::try_from(limit).unwrap_or(i64::MAX);
        let now = i64::try_from(unix_ms()).unwrap_or(i64::MAX);
        let until = i64::try_from(lease.expires_at_ms).unwrap_or(i64::MAX);
        self.client(|client| {
            let rows = client
                .query(
                    "UPDATE webhooks SET held_until = $1 WHERE seq IN (
                         SELECT seq FROM webhooks WHERE held_until IS NULL OR held_until < $2
                         ORDER BY seq LIMIT $3 FOR UPDATE SKIP LOCKED)
                     RETURNING seq, id, url, event, body, created_at",
                    &[&until, &now, &limit],
                )
                .map_err(db_error)?;
            let mut claimed = rows
                .iter()
                .map(|row| {
                    Ok((
                        get::<i64>(row, 0)?,
                        PendingWebhook {
                            id: get(row, 1)?,
                            url: get(row, 2)?,
                            event: get(row, 3)?,
                            body: get(row, 4)?,
                            created_at: instant(row, 5)?,
                        },
                    ))
                })
                .collect::<StoreResult<Vec<_>>>()?;
            claimed.sort_by_key(|(seq, _)| *seq);
            Ok(claimed.into_iter().map(|(_, w)| w).collect())
        })
    }

    fn pending_webhooks(&self, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let limit = i64::try_from(limit).unwrap_or(i64::MAX);
        self.client(|client| {
            let rows = client
                .query(
                    "SELECT id, url, event, body, created_at FROM webhooks ORDER BY seq LIMIT $1",
                    &[&limit],
                )
                .map_err(db_error)?;
            rows.iter()
                .map(|row| {
                    Ok(PendingWebhook {
                        id: get(row, 0)?,
                        url: get(row, 1)?,
                        event: get(row, 2)?,
                        body: get(row, 3)?,
                        created_at: instant(row, 4)?,
                    })
                })
                .collect()
        })
    }

    fn pending_webhook_count(&self) -> StoreResult<usize> {
        self.client(|client| {
            let row = client
                .query_one("SELECT count(*) FROM webhooks", &[])
                .map_err(db_error)?;
            Ok(unsigned(&row, 0)? as usize)
        })
    }

    fn is_shared(&self) -> bool {
        true
    }

    /// LISTENs on a connection of its own (reconnecting after a failure)
    /// and calls `wake` on every notification a run made queued sends.
    fn watch_queue(&self, wake: Arc<dyn Fn() -> bool + Send + Sync>) {
        let mut session = self.session.clone();
        // An idle LISTEN connection sends nothing: keepalives find a dead
        // peer (a failover, a partition) within seconds, not hours.
        session
            .keepalives(true)
            .keepalives_idle(Duration::from_secs(10));
        let closed = Arc::clone(&self.closed);
        let listener = std::thread::Builder::new()
            .name("ridgeline-pg-listen".into())
            .spawn(move || {
                use std::sync::atomic::Ordering;
                while !closed.load(Ordering::Acquire) {
                    let listened = session.connect(NoTls).and_then(|mut client| {
                        client.batch_execute(&format!("LISTEN {QUEUE_CHANNEL}"))?;
                        while !closed.load(Ordering::Acquire) {
                            use postgres::fallible_iterator::FallibleIterator;
                            let mut notes = client.notifications();
                            let mut waiting = notes.timeout_iter(Duration::from_secs(1));
                            while waiting.next()?.is_some() {
                                if !wake() {
                                    return Ok(());
                                }
                            }
                        }
                        Ok(())
                    });
                    match listened {
                        // The runner stopped listening.
                        Ok(()) if !closed.load(Ordering::Acquire) => return,
                        Ok(()) => {}
                        Err(e) => {
                            tracing::warn!(error = %error::describe(&e), "queue listener lost its connection; polling until it is back");
                            std::thread::sleep(Duration::from_secs(1));
                        }
                    }
                }
            });
        if let Err(e) = listener {
            tracing::warn!(error = %e, "cannot start the queue listener; polling only");
        }
    }

    fn is_ready(&self) -> bool {
        // On a thread of its own, so a server that stops answering
        // mid-query cannot hold the probe past its timeout (the thread
        // ends with the connection's own timeouts).
        let Ok(pool) = self.pool.get().cloned() else {
            return false;
        };
        let (answer, answered) = std::sync::mpsc::channel();
        let probe = std::thread::Builder::new()
            .name("ridgeline-pg-ready".into())
            .spawn(move || {
                let ok = pool
                    .get_timeout(READY_TIMEOUT)
                    .is_ok_and(|mut conn| conn.simple_query("SELECT 1").is_ok());
                let _ = answer.send(ok);
            });
        probe.is_ok() && answered.recv_timeout(READY_TIMEOUT).unwrap_or(false)
    }
}
