//! Where jobs, studies, terrains and idempotency keys live.
//!
//! [`Store`] is the one seam: [`MemoryStore`] keeps everything in process
//! (tests, `--store memory`), [`SqliteStore`] persists it in an embedded
//! SQLite file so a restart loses no accepted job, and [`PgStore`] keeps it
//! in a PostgreSQL database (`--store postgres`).
//!
//! Every method is short and never blocks on computation, so HTTP reads
//! stay fast while the solver pool works; the one exception,
//! [`Store::terrain_grid`], decodes a terrain's heights, and the job
//! service caches what it decodes. Live progress (iteration, best
//! cost) is not written here on every iteration: the runner keeps it in
//! memory and writes it with each lease renewal, once a second.

mod collection;
mod encoding;
mod lock;
mod memory;
mod postgres;
mod sqlite;
#[cfg(test)]
mod test_db;
#[cfg(test)]
mod tests;
mod typed;

pub use memory::MemoryStore;
pub use postgres::{BadDatabaseUrl, DatabaseUrl, PgOptions, PgStore, DEFAULT_POOL_SIZE};
pub use sqlite::SqliteStore;
pub use typed::TypedRuns;

use super::ids::{JobId, StudyId, TerrainId};
use super::model::{Job, JobStatus, Lease, Page, TerrainRecord};
use super::owner::Owner;
use super::run::{Run, RunId, RunKind};
use super::time::Timestamp;
use crate::optim::AlgorithmSpec;
use crate::planning::{ScenarioSpec, Symmetry};
use crate::terrain::GeoFrame;
use crate::terrain::Terrain;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

// Ids are typed (`super::ids`) and made by the store at insert: random, so
// they do not order anything. Each row also has a sequence number that
// increases and is never reused; listings are newest first by it, and a
// cursor is the number of a page's last item.

/// The store could not do what was asked (disk full, file locked or
/// corrupt, a record it cannot read).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("store error: {message}")]
pub struct StoreError {
    /// True when retrying later may succeed (busy, disk full, I/O).
    pub transient: bool,
    /// True when an idempotency key was used meanwhile (another replica's
    /// submission): nothing was stored; read the key's record again.
    pub key_taken: bool,
    pub message: String,
}

impl StoreError {
    pub fn transient(message: impl Into<String>) -> Self {
        StoreError {
            transient: true,
            key_taken: false,
            message: message.into(),
        }
    }

    pub fn permanent(message: impl Into<String>) -> Self {
        StoreError {
            transient: false,
            key_taken: false,
            message: message.into(),
        }
    }

    /// [`KeyRecord::replaces`] was not the key's last use.
    pub fn key_taken(key: &KeyRecord) -> Self {
        StoreError {
            transient: false,
            key_taken: true,
            message: format!("the idempotency key {:?} was used meanwhile", key.key),
        }
    }
}

pub type StoreResult<T> = Result<T, StoreError>;

/// What it takes to run a job again after a restart (the job record holds
/// the algorithm, budget and seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobRecipe {
    pub scenario: ScenarioSpec,
}

/// What it takes to run a study again after a restart (the record holds
/// the budget, seed and runs; the algorithms are kept here with their
/// parameters, the record lists their names only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRecipe {
    pub scenario: ScenarioSpec,
    pub algorithms: Vec<AlgorithmSpec>,
    /// Equal-evaluation budget of every run, if any.
    pub evaluations: Option<u64>,
    /// The algorithm the others are rank-sum tested against.
    pub reference: String,
    /// The frames of the runs (`StudySpec::symmetries`; recipes from
    /// before frames read as `[identity]`).
    #[serde(default = "Symmetry::identity_only")]
    pub symmetries: Vec<Symmetry>,
    /// Several equal-evaluation budgets, ascending (`StudySpec::budgets`;
    /// then `evaluations` is none). Empty: `evaluations` alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub budgets: Vec<u64>,
    /// The generated instances the runs plan on instead of `scenario`
    /// (`StudySpec::instances`). Empty: `scenario`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub instances: Vec<ScenarioSpec>,
}

impl StudyRecipe {
    /// What a study run plans on: its instance, or the study's scenario.
    pub fn run_recipe(&self, instance: usize) -> JobRecipe {
        JobRecipe {
            scenario: self
                .instances
                .get(instance)
                .unwrap_or(&self.scenario)
                .clone(),
        }
    }

    /// The recipes of the study's runs, by instance, each made once
    /// (`make` encodes one) however many runs share it.
    pub fn run_recipes<T>(
        &self,
        make: impl Fn(Recipe) -> StoreResult<T>,
    ) -> StoreResult<RunRecipes<T>> {
        let by_instance = (0..self.instances.len().max(1))
            .map(|i| make(Recipe::Job(self.run_recipe(i))))
            .collect::<StoreResult<_>>()?;
        Ok(RunRecipes { by_instance })
    }
}

/// The encoded recipes of a study's runs ([`StudyRecipe::run_recipes`]).
pub struct RunRecipes<T> {
    by_instance: Vec<T>,
}

impl<T> RunRecipes<T> {
    /// The recipe of `job`, a run of the study.
    pub fn of(&self, job: &Job) -> StoreResult<&T> {
        let instance = job.study_run.map_or(0, |r| r.instance);
        self.by_instance.get(instance).ok_or_else(|| {
            StoreError::permanent(format!(
                "run {} names instance {instance}, which its study does not have",
                job.id
            ))
        })
    }
}

/// What it takes to run a run again: its kind's recipe.
#[derive(Clone, Debug, PartialEq)]
pub enum Recipe {
    /// A plan job's or a study run's.
    Job(JobRecipe),
    Study(StudyRecipe),
}

impl Recipe {
    /// Fails unless it is the recipe of a run of `run`'s kind.
    pub fn check_fits(&self, run: &Run) -> StoreResult<()> {
        match (self, run) {
            (Recipe::Job(_), Run::Job(_)) | (Recipe::Study(_), Run::Study(_)) => Ok(()),
            _ => Err(StoreError::permanent(format!(
                "{} cannot be stored with another kind's recipe",
                run.id()
            ))),
        }
    }

    pub fn into_job(self) -> Option<JobRecipe> {
        match self {
            Recipe::Job(recipe) => Some(recipe),
            Recipe::Study(_) => None,
        }
    }

    pub fn into_study(self) -> Option<StudyRecipe> {
        match self {
            Recipe::Study(recipe) => Some(recipe),
            Recipe::Job(_) => None,
        }
    }
}

/// A job a replica has just claimed, with what it takes to run it.
#[derive(Clone, Debug, PartialEq)]
pub struct Claimed {
    pub job: Job,
    pub recipe: JobRecipe,
}

/// A cancellation asked of a job that has not ended: a queued one ends
/// cancelled at once, a running one is asked to stop; false (unchanged)
/// for one that has ended.
pub fn cancel_run(job: &mut Job) -> bool {
    if job.run.status.is_finished() {
        return false;
    }
    job.cancel_requested = true;
    if job.run.status == JobStatus::Queued {
        job.run.finish(JobStatus::Cancelled);
    }
    true
}

/// Fails unless `after`, a change of `before`, is still the same run (its
/// id and kind): a store writes a change in the place of the run it read.
pub fn check_same_run(before: &Run, after: &Run) -> StoreResult<()> {
    if before.id() == after.id() && before.kind() == after.kind() {
        Ok(())
    } else {
        Err(StoreError::permanent(format!(
            "a change of {} may not make it another run",
            before.id()
        )))
    }
}

/// Which POST an idempotency key was used on: keys are per endpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyScope {
    Jobs,
    Studies,
}

impl KeyScope {
    pub fn as_str(self) -> &'static str {
        match self {
            KeyScope::Jobs => "jobs",
            KeyScope::Studies => "studies",
        }
    }
}

/// A used `Idempotency-Key`: the request it was used for and what it made.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyRecord {
    pub scope: KeyScope,
    pub key: String,
    /// SHA-256 (hex) of the canonical request body.
    pub fingerprint: String,
    /// The job or study id the first request made.
    pub resource: String,
    /// When the key was first used.
    pub created_at: Timestamp,
    /// Storing: the `created_at` of the use this one replaces (one the
    /// window has expired, or whose job is forgotten), `None` for a key
    /// never used. Another use found instead (another replica's, made
    /// meanwhile) is kept, and the store fails with
    /// [`StoreError::key_taken`]. Always `None` when read back.
    pub replaces: Option<Timestamp>,
}

/// A webhook not yet delivered (nor given up): the outbox row that makes
/// deliveries survive a restart.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PendingWebhook {
    /// The delivery id (`Ridgeline-Delivery`, the same on every attempt).
    pub id: String,
    pub url: String,
    /// E.g. `job.succeeded`.
    pub event: String,
    /// The JSON body, exactly as signed.
    pub body: Vec<u8>,
    /// When it was queued.
    pub created_at: Timestamp,
}

/// What [`Store::prune`] forgets.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Retention {
    /// Finished jobs kept, and finished studies kept (the newest).
    pub keep: usize,
    /// Finished jobs and studies that finished before this instant are
    /// forgotten, whatever their number.
    pub finished_before: Option<Timestamp>,
    /// Idempotency keys first used before this instant are forgotten.
    pub keys_before: Option<Timestamp>,
}

/// Storage of everything the service knows.
///
/// The closures a store is handed (`build`, `change`) are `Send`: a store
/// may run them on a thread of its own, inside its transaction (the
/// PostgreSQL store does when it is called from async code).
pub trait Store: Send + Sync {
    /// Stores a new run (durably, before it returns) after every run so
    /// far, with what it takes to run it again (its kind's recipe) and, in
    /// the same transaction, the idempotency key it was submitted under
    /// (its `resource` set to the run's id), so a crash cannot keep one
    /// without the other.
    fn insert_run(&self, run: &Run, recipe: &Recipe, key: Option<&KeyRecord>) -> StoreResult<()>;
    /// A run with its result.
    fn run(&self, id: RunId) -> StoreResult<Option<Run>>;
    /// What a run was made from (its scenario; a study's algorithms,
    /// budget and reference), for running or drawing it after it was read
    /// back without one.
    fn recipe(&self, id: RunId) -> StoreResult<Option<Recipe>>;
    /// Applies `change` to a run atomically and returns the result (a
    /// change of its id or kind is not kept).
    fn update_run(
        &self,
        id: RunId,
        change: &mut (dyn FnMut(&mut Run) + Send),
    ) -> StoreResult<Option<Run>>;
    /// Forgets a run (one the queue refused); a study's runs go with it.
    fn remove_run(&self, id: RunId) -> StoreResult<()>;
    /// Runs of one kind newest first (without results), optionally with
    /// one status and one owner only, after `cursor`.
    fn list_runs(
        &self,
        kind: RunKind,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Run>>;
    /// Every running job, a study's runs included, oldest first, without
    /// results (what the reaper looks at: a few per replica).
    fn running_jobs(&self) -> StoreResult<Vec<Job>>;

    /// Claims the first queued job for `lease.replica`: queued → running
    /// ([`crate::jobs::RunInfo::claim`]) in one step, so replicas claiming
    /// at the same moment take different jobs, or none. Runs are claimed in
    /// the order their requests were stored, a study's runs in their
    /// study's turn (then in table order). A queued study met first is
    /// fanned out in the same transaction (the study starts and the jobs
    /// of its runs are stored, queued), and the claim goes on from there.
    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>>;
    /// How many jobs and studies wait to be claimed (every replica's), of
    /// one owner only or of all; a study's runs are not counted.
    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize>;
    /// How many runs of started studies wait to be claimed (every
    /// replica's): with [`Store::queued_runs`], the work waiting for a
    /// solver thread.
    fn queued_study_runs(&self) -> StoreResult<usize>;
    /// The jobs a study fanned out into, in (algorithm, run) order, with
    /// their results or without; none before it started.
    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>>;
    /// Asks every run of a study that has not ended to stop, in one
    /// transaction ([`cancel_run`]); gives the runs left running (their
    /// replicas stop them).
    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>>;

    /// Stores an uploaded terrain under a new random id, unless the
    /// uploaded terrains, or its owner's, would then exceed `quota`
    /// (checked and stored in one step, so concurrent uploads cannot
    /// overshoot it).
    fn insert_terrain(
        &self,
        new: &NewTerrain,
        quota: &TerrainQuota,
    ) -> Result<TerrainRecord, InsertTerrainError>;
    /// Stores a built-in terrain under its own id (`builtin:NAME`), in the
    /// place of an earlier one of that id. Built-ins come from the code at
    /// every start, so a persistent store need not keep their heights.
    fn put_builtin_terrain(&self, record: &TerrainRecord, grid: Arc<Terrain>) -> StoreResult<()>;
    /// A terrain's metadata; never reads its heights.
    fn terrain(&self, id: &TerrainId) -> StoreResult<Option<TerrainRecord>>;
    /// A terrain's grid: a persistent store decodes it from its heights on
    /// every call (the service caches it), others share what they hold.
    fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>>;
    /// Metadata only, newest first: the built-ins and the uploads (of one
    /// owner only, or of all).
    fn list_terrains(
        &self,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<TerrainRecord>>;
    /// How many uploaded terrains are stored, and their heights' bytes
    /// (of one owner only, or of all).
    fn terrain_usage(&self, owner: Option<&Owner>) -> StoreResult<TerrainUsage>;
    /// Removes a terrain unless a queued or running job or study uses it.
    fn delete_terrain(&self, id: &TerrainId) -> Result<(), DeleteError>;

    /// The record of an `Idempotency-Key` on `scope`, if it was used.
    fn idempotency_key(&self, scope: KeyScope, key: &str) -> StoreResult<Option<KeyRecord>>;
    fn set_idempotency_key(&self, record: &KeyRecord) -> StoreResult<()>;

    /// Forgets finished jobs and studies and idempotency keys as
    /// `retention` says (and the keys of forgotten jobs and studies, and
    /// the runs of forgotten studies); returns how many jobs and studies
    /// it forgot (not counting runs of studies, which retention does not
    /// count either).
    fn prune(&self, retention: &Retention) -> StoreResult<usize>;

    /// Keeps a webhook until [`Store::remove_webhook`] (delivered or given up).
    fn insert_webhook(&self, webhook: &PendingWebhook) -> StoreResult<()>;
    fn remove_webhook(&self, id: &str) -> StoreResult<()>;
    /// Claims at most `limit` pending webhooks, oldest first, that no
    /// replica holds (or whose hold has expired), for `lease.replica` until
    /// the lease expires: one replica at a time sends each.
    fn claim_webhooks(&self, lease: &Lease, limit: usize) -> StoreResult<Vec<PendingWebhook>>;
    /// At most `limit` pending webhooks, oldest first.
    fn pending_webhooks(&self, limit: usize) -> StoreResult<Vec<PendingWebhook>>;
    /// How many webhooks are pending.
    fn pending_webhook_count(&self) -> StoreResult<usize>;
    /// Whether the store answers (readiness).
    fn is_ready(&self) -> bool;
    /// Whether other processes may use the store at the same time: then a
    /// running run under a lease that holds is a live replica's.
    fn is_shared(&self) -> bool {
        false
    }
    /// Calls `wake` whenever another process may have queued a run (a
    /// shared store that can tell; the others never need to), until it
    /// returns false.
    fn watch_queue(&self, wake: Arc<dyn Fn() -> bool + Send + Sync>) {
        let _ = wake;
    }
}

/// An uploaded terrain to store.
#[derive(Clone, Debug)]
pub struct NewTerrain {
    pub grid: Arc<Terrain>,
    /// Its CRS and WGS 84 footprint; `None` for local-only terrains.
    pub geo: Option<GeoFrame>,
    pub created_at: Timestamp,
    /// The API key that uploads it, if keys are on.
    pub owner: Option<Owner>,
}

/// Most uploaded terrains a store keeps (built-ins are not counted), in
/// all and of one owner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TerrainQuota {
    pub max_terrains: usize,
    /// Of heights, 4 bytes a cell (`TerrainRecord::stored_bytes`).
    pub max_bytes: u64,
    /// The same two limits for the terrains of one owner (API key).
    pub max_terrains_per_key: usize,
    pub max_bytes_per_key: u64,
}

impl TerrainQuota {
    /// No limit (tests).
    pub const NONE: TerrainQuota = TerrainQuota {
        max_terrains: usize::MAX,
        max_bytes: u64::MAX,
        max_terrains_per_key: usize::MAX,
        max_bytes_per_key: u64::MAX,
    };

    /// The limit a terrain of `bytes` would exceed, if any, on top of what
    /// all uploads take (`usage`) and what its owner's take (`owned`; none
    /// for a terrain without owner).
    pub fn refuses(
        &self,
        usage: TerrainUsage,
        owned: Option<TerrainUsage>,
        bytes: u64,
    ) -> Option<InsertTerrainError> {
        let over = |used: TerrainUsage, limits: [(&'static str, u64); 2]| {
            let [(count_limit, max_count), (bytes_limit, max_bytes)] = limits;
            if used.count as u64 >= max_count {
                Some(InsertTerrainError::Full {
                    limit: count_limit,
                    value: max_count,
                    used: used.count as u64,
                })
            } else if used.bytes.saturating_add(bytes) > max_bytes {
                Some(InsertTerrainError::Full {
                    limit: bytes_limit,
                    value: max_bytes,
                    used: used.bytes,
                })
            } else {
                None
            }
        };
        let per_key = [
            ("max_terrains_per_key", self.max_terrains_per_key as u64),
            ("max_terrain_bytes_per_key", self.max_bytes_per_key),
        ];
        owned.and_then(|owned| over(owned, per_key)).or_else(|| {
            over(
                usage,
                [
                    ("max_terrains", self.max_terrains as u64),
                    ("max_terrain_bytes", self.max_bytes),
                ],
            )
        })
    }
}

/// What the uploaded terrains take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TerrainUsage {
    pub count: usize,
    pub bytes: u64,
}

/// Why a terrain was not stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InsertTerrainError {
    /// The quota's `limit` (of `value`) is reached; `used` is what is stored.
    Full {
        limit: &'static str,
        value: u64,
        used: u64,
    },
    Store(StoreError),
}

impl From<StoreError> for InsertTerrainError {
    fn from(e: StoreError) -> Self {
        InsertTerrainError::Store(e)
    }
}

/// Why a terrain could not be deleted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeleteError {
    NotFound,
    Builtin,
    /// A queued or running job or study flies over it.
    InUse(String),
    Store(StoreError),
}

impl From<StoreError> for DeleteError {
    fn from(e: StoreError) -> Self {
        DeleteError::Store(e)
    }
}
