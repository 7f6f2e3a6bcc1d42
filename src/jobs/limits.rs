//! The limits the settings put on what one request may ask and hold.

use std::time::Duration;

/// Limits enforced on every request (the settings give them).
#[derive(Clone, Debug)]
pub struct Limits {
    pub max_evaluations: u64,
    pub max_dem_cells: usize,
    pub max_body_bytes: usize,
    /// Largest DEM file body (decompressed) of a terrain upload.
    pub max_upload_bytes: usize,
    /// Terrain uploads read and decoded at once (the API's semaphore).
    pub max_concurrent_uploads: usize,
    pub job_deadline: Duration,
    pub retained_jobs: usize,
    pub max_study_runs: usize,
    pub max_elevation_samples: usize,
    /// Finished jobs and studies are forgotten this long after they end.
    pub retention: Option<Duration>,
    /// How long an `Idempotency-Key` is remembered.
    pub idempotency_window: Duration,
    /// Estimated peak memory of one job or study ([`crate::optim::run_bytes`]).
    pub max_job_memory_bytes: u64,
    /// Times the service may stop while a run runs before the run fails.
    pub max_attempts: u32,
    /// Budget of the cache of decoded terrain grids.
    pub terrain_cache_bytes: u64,
    /// Uploaded terrains kept, in number and in bytes of heights.
    pub max_terrains: usize,
    pub max_terrain_bytes: u64,
    /// What one API key may hold: runs waiting to be claimed, and uploaded
    /// terrains in number and bytes (admin keys are not held to these).
    pub max_queued_per_key: usize,
    pub max_terrains_per_key: usize,
    pub max_terrain_bytes_per_key: u64,
}
