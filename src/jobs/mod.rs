//! Jobs: the job model and lifecycle, the store, the solver pool.
//!
//! Dependencies: `jobs → planning → {terrain, optim}`; nothing here knows
//! about HTTP.

mod events;
mod fan_out;
mod ids;
mod model;
mod owner;
mod pool;
mod runner;
mod service;
mod store;
mod store_health;
mod terrain_cache;
mod time;

pub use events::{EventFanout, JobEvents};
pub use ids::{BadId, JobId, StudyId, TerrainId, Token};
pub use model::{
    Job, JobProgress, JobStatus, Lease, LoadedTerrain, Page, RunInfo, Study, StudyProgress,
    StudyRun, TerrainRecord, TerrainView, Timestamps,
};
pub use owner::{Caller, Owner};
pub use pool::{PoolStats, QueueFull, SolverPool};
pub use runner::{LiveState, Reaped, ReplicaSettings};
pub use service::{JobService, Limits, NewJob, NewRun, NewStudy, ServiceError, ServiceResult};
pub use store::{
    BadDatabaseUrl, DatabaseUrl, DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope,
    MemoryStore, NewTerrain, PendingWebhook, PgOptions, PgStore, Retention, SqliteStore, Store,
    StoreError, StoreResult, StudyRecipe, TerrainQuota, TerrainUsage, DEFAULT_POOL_SIZE,
};
pub use terrain_cache::CacheStats;
pub use time::{unix_ms, Timestamp};
