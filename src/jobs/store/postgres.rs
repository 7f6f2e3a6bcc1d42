//! The shared store: a PostgreSQL database (`--store postgres`).
//!
//! The tables are the SQLite store's (see `migrations/0001_initial.sql`):
//! records, results and recipes as JSON text beside the indexed columns
//! the queries filter on, terrain heights as little-endian `f32` bytes
//! that only [`Store::terrain_grid`] reads. Nothing is cached in memory
//! but the built-in terrains this process registered (they come from the
//! code), so several processes on one database see the same rows.
//!
//! Atomicity: every change is one transaction. `update_run` locks the row (`SELECT … FOR UPDATE`) while the closure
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
    finished_at, from_json, heights_blob, heights_of, parse_id, recipe_column, recipe_of,
    run_columns, run_of, seq_param, status_name, to_json,
};
use super::{
    cancel_run, check_same_run, Claimed, DeleteError, InsertTerrainError, KeyRecord, KeyScope,
    NewTerrain, PendingWebhook, Recipe, Retention, Store, StoreError, StoreResult, StudyRecipe,
    TerrainQuota, TerrainUsage,
};
use crate::jobs::fan_out::fan_out;
use crate::jobs::ids::{JobId, StudyId, TerrainId};
use crate::jobs::model::{Job, JobStatus, Lease, Page, Study, TerrainRecord};
use crate::jobs::owner::Owner;
use crate::jobs::run::{Run, RunId, RunKind};
use crate::jobs::time::{unix_ms, Timestamp};
use crate::terrain::GeoFrame;
use crate::terrain::{Terrain, TerrainInfo};
use error::{db_error, pool_error};
use off_runtime::{off_runtime, DropOffRuntime};
use postgres::types::FromSql;
use postgres::{Client, GenericClient, NoTls, Row, Transaction};
use r2d2_postgres::PostgresConnectionManager;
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

/// The columns a run is read from, in [`run_from`]'s order.
const RUN_COLUMNS: &str = "kind, record, result";

/// A run from a row of [`RUN_COLUMNS`].
fn run_from(row: &Row) -> StoreResult<Run> {
    run_of(get(row, 0)?, get(row, 1)?, get::<Option<&str>>(row, 2)?)
}

/// A run as stored: its record with its result. `lock` takes the row lock
/// until the transaction ends.
fn read_run(client: &mut impl GenericClient, id: RunId, lock: bool) -> StoreResult<Option<Run>> {
    let lock = if lock { " FOR UPDATE" } else { "" };
    let sql = format!("SELECT {RUN_COLUMNS} FROM runs WHERE id = $1{lock}");
    let Some(row) = client
        .query_opt(&sql, &[&id.to_string()])
        .map_err(db_error)?
    else {
        return Ok(None);
    };
    run_from(&row).map(Some)
}

fn read_recipe(client: &mut impl GenericClient, id: RunId) -> StoreResult<Option<Recipe>> {
    let row = client
        .query_opt(
            "SELECT kind, recipe FROM runs WHERE id = $1",
            &[&id.to_string()],
        )
        .map_err(db_error)?;
    row.map(|row| recipe_of(get(&row, 0)?, get(&row, 1)?))
        .transpose()
}

/// Writes a run's columns back (the record without its result, which has
/// a column of its own).
fn write_run(tx: &mut Transaction<'_>, run: &Run) -> StoreResult<()> {
    let (record, result) = run_columns(run)?;
    let info = run.info();
    tx.execute(
        "UPDATE runs SET status = $2, finished_at = $3, record = $4, result = $5 WHERE id = $1",
        &[
            &run.id().to_string(),
            &status_name(info.status),
            &finished_at(info),
            &record,
            &result,
        ],
    )
    .map_err(db_error)?;
    Ok(())
}

/// Stores a new run (its recipe as JSON) after every row so far, to be
/// claimed in its own turn or, for a study's run, in `turn` (its study's
/// number).
fn insert_run_row(
    tx: &mut Transaction<'_>,
    run: &Run,
    recipe: &str,
    turn: Option<i64>,
) -> StoreResult<()> {
    let seq = seq_param(next_seq(tx, "run_numbers")?);
    let info = run.info();
    tx.execute(
        "INSERT INTO runs
         (seq, id, kind, status, terrain, finished_at, record, result, recipe, owner, study,
          turn)
         VALUES ($1, $2, $3, $4, $5, NULL, '{}', NULL, $6, $7, $8, $9)",
        &[
            &seq,
            &run.id().to_string(),
            &run.kind().as_str(),
            &status_name(info.status),
            &info.terrain.to_string(),
            &recipe,
            &info.owner.as_ref().map(Owner::as_str),
            &run.study().map(|s| s.to_string()),
            &turn.unwrap_or(seq),
        ],
    )
    .map_err(db_error)?;
    write_run(tx, run)
}

/// Starts a queued study (its row locked by the claim) and queues the jobs
/// of its runs ([`fan_out`]).
fn fan_out_study(
    tx: &mut Transaction<'_>,
    mut study: Study,
    recipe: &StudyRecipe,
    turn: i64,
) -> StoreResult<()> {
    let runs = fan_out(&mut study, recipe);
    write_run(tx, &Run::Study(study))?;
    let recipes = recipe.run_recipes(|r| recipe_column(&r))?;
    for job in runs {
        let run_recipe = recipes.of(&job)?;
        insert_run_row(tx, &Run::Job(job), run_recipe, Some(turn))?;
    }
    Ok(())
}

/// The jobs among `rows` of [`RUN_COLUMNS`] (a study's runs, the running).
fn jobs_from(rows: &[Row]) -> StoreResult<Vec<Job>> {
    let runs = rows
        .iter()
        .map(run_from)
        .collect::<StoreResult<Vec<Run>>>()?;
    Ok(runs.into_iter().filter_map(Run::into_job).collect())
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
    fn insert_run(&self, run: &Run, recipe: &Recipe, key: Option<&KeyRecord>) -> StoreResult<()> {
        recipe.check_fits(run)?;
        let recipe = recipe_column(recipe)?;
        self.write(|tx| {
            insert_run_row(tx, run, &recipe, None)?;
            if let Some(key) = key {
                keep_key(tx, key, &run.id().to_string())?;
            }
            Ok(())
        })?;
        self.notify_queued();
        Ok(())
    }

    fn run(&self, id: RunId) -> StoreResult<Option<Run>> {
        self.client(|client| read_run(client, id, false))
    }

    fn recipe(&self, id: RunId) -> StoreResult<Option<Recipe>> {
        self.client(|client| read_recipe(client, id))
    }

    fn update_run(
        &self,
        id: RunId,
        change: &mut (dyn FnMut(&mut Run) + Send),
    ) -> StoreResult<Option<Run>> {
        let changed = self.write(|tx| {
            let Some(before) = read_run(tx, id, true)? else {
                return Ok(None);
            };
            let mut run = before.clone();
            change(&mut run);
            check_same_run(&before, &run)?;
            write_run(tx, &run)?;
            Ok(Some(run))
        })?;
        if changed
            .as_ref()
            .is_some_and(|r| r.info().status == JobStatus::Queued)
        {
            self.notify_queued();
        }
        Ok(changed)
    }

    fn remove_run(&self, id: RunId) -> StoreResult<()> {
        self.client(|client| {
            client
                .execute(
                    "DELETE FROM runs WHERE id = $1 OR study = $1",
                    &[&id.to_string()],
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
        self.client(|client| {
            let rows = client
                .query(
                    "SELECT seq, kind, record FROM runs
                     WHERE kind = $1 AND seq < $2 AND ($3::text IS NULL OR status = $3)
                         AND ($4::text IS NULL OR owner = $4)
                     ORDER BY seq DESC LIMIT $5",
                    &[
                        &kind.as_str(),
                        &page_upper(cursor),
                        &status.map(status_name),
                        &owner.map(Owner::as_str),
                        &page_limit(limit),
                    ],
                )
                .map_err(db_error)?;
            let mut items = Vec::with_capacity(rows.len());
            for row in &rows {
                let run = run_of(get(row, 1)?, get(row, 2)?, None)?;
                items.push((unsigned(row, 0)?, run));
            }
            Ok(to_page(items, limit))
        })
    }

    fn running_jobs(&self) -> StoreResult<Vec<Job>> {
        self.client(|client| {
            let rows = client
                .query(
                    "SELECT kind, record, NULL FROM runs
                     WHERE status = 'running' AND kind != 'study' ORDER BY seq",
                    &[],
                )
                .map_err(db_error)?;
            jobs_from(&rows)
        })
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        let mut fanned_out = false;
        let claimed = self.write(|tx| loop {
            // Rows another replica is claiming are skipped, not waited for.
            let Some(row) = tx
                .query_opt(
                    "SELECT kind, record, recipe, turn FROM runs WHERE status = 'queued'
                     ORDER BY turn, seq LIMIT 1 FOR UPDATE SKIP LOCKED",
                    &[],
                )
                .map_err(db_error)?
            else {
                return Ok(None);
            };
            let kind: &str = get(&row, 0)?;
            match (
                run_of(kind, get(&row, 1)?, None)?,
                recipe_of(kind, get(&row, 2)?)?,
            ) {
                (Run::Study(study), Recipe::Study(recipe)) => {
                    fan_out_study(tx, study, &recipe, get(&row, 3)?)?;
                    fanned_out = true;
                }
                (Run::Job(mut job), Recipe::Job(recipe)) => {
                    job.run.claim(lease);
                    write_run(tx, &Run::Job(job.clone()))?;
                    return Ok(Some(Claimed { job, recipe }));
                }
                (run, _) => {
                    return Err(StoreError::permanent(format!(
                        "{} is stored with another kind's recipe",
                        run.id()
                    )))
                }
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
                    "SELECT count(*) FROM runs
                     WHERE status = 'queued' AND kind != 'study_run'
                         AND ($1::text IS NULL OR owner = $1)",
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
                    "SELECT kind, record, result FROM runs WHERE study = $1
                     AND status IN ('queued', 'running') ORDER BY seq FOR UPDATE",
                    &[&study.to_string()],
                )
                .map_err(db_error)?;
            let mut running = Vec::new();
            for mut job in jobs_from(&rows)? {
                if cancel_run(&mut job) {
                    if job.run.status == JobStatus::Running {
                        running.push(job.id);
                    }
                    write_run(tx, &Run::Job(job))?;
                }
            }
            Ok(running)
        })
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        self.client(|client| {
            let row = client
                .query_one(
                    "SELECT count(*) FROM runs WHERE status = 'queued' AND kind = 'study_run'",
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
                    "SELECT kind, record, CASE WHEN $2 THEN result END FROM runs
                     WHERE study = $1 ORDER BY seq",
                    &[&study.to_string(), &results],
                )
                .map_err(db_error)?;
            let mut runs = jobs_from(&rows)?;
            runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
            Ok(runs)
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
                    "SELECT id FROM runs
                     WHERE terrain = $1 AND status IN ('queued', 'running')
                         AND kind != 'study_run'
                     ORDER BY kind = 'study', seq LIMIT 1",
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
            if let Some(before) = retention.finished_before.map(|at| at.to_string()) {
                forgotten += tx
                    .execute(
                        "DELETE FROM runs
                         WHERE finished_at IS NOT NULL AND finished_at < $1
                             AND kind != 'study_run'",
                        &[&before],
                    )
                    .map_err(db_error)?;
            }
            // `keep` of each kind: the newest finished plan jobs and studies.
            for kind in [RunKind::Plan, RunKind::Study] {
                forgotten += tx
                    .execute(
                        "DELETE FROM runs WHERE seq IN (
                             SELECT seq FROM runs WHERE finished_at IS NOT NULL AND kind = $2
                             ORDER BY seq DESC OFFSET $1)",
                        &[&keep, &kind.as_str()],
                    )
                    .map_err(db_error)?;
            }
            tx.execute(
                "DELETE FROM runs r WHERE r.study IS NOT NULL
                     AND NOT EXISTS (SELECT 1 FROM runs s WHERE s.id = r.study AND s.kind = 'study')",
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
                "DELETE FROM idempotency_keys k
                 WHERE NOT EXISTS (SELECT 1 FROM runs r WHERE r.id = k.resource);",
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
