//! Jobs: the job model and lifecycle, the store, the solver pool.
//!
//! Dependencies: `jobs → planning → {terrain, optim}`; nothing here knows
//! about HTTP.

mod admission;
mod error;
mod events;
mod fan_out;
mod idempotency;
mod ids;
mod limits;
mod model;
mod owner;
mod pool;
mod run;
mod runner;
mod service;
mod store;
mod store_health;
mod submission;
mod terrain_cache;
mod terrain_registry;
mod time;
mod view;

pub use error::{ServiceError, ServiceResult};
pub use events::{EventFanout, JobEvents};
pub use ids::{BadId, JobId, StudyId, TerrainId, Token};
pub use limits::Limits;
pub use model::{
    Job, JobProgress, JobStatus, Lease, LoadedTerrain, Page, RunInfo, Study, StudyProgress,
    StudyRun, TerrainRecord, TerrainView, Timestamps,
};
pub use owner::{Caller, Owner};
pub use pool::{PoolStats, QueueFull, SolverPool};
pub use run::{Run, RunId, RunKind};
pub use runner::{LiveState, Reaped, ReplicaSettings};
pub use service::JobService;
pub use store::{
    BadDatabaseUrl, DatabaseUrl, DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope,
    MemoryStore, NewTerrain, PendingWebhook, PgOptions, PgStore, Recipe, Retention, SqliteStore,
    Store, StoreError, StoreResult, StudyRecipe, TerrainQuota, TerrainUsage, TypedRuns,
    DEFAULT_POOL_SIZE,
};
pub use submission::{NewJob, NewRun, NewStudy, StudyBudget};
pub use terrain_cache::CacheStats;
pub use terrain_registry::TerrainRegistry;
pub use time::{unix_ms, Timestamp};
pub use view::{JobView, StudyView};
