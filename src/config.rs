//! Service settings: every one is a `serve` flag with a `RIDGELINE_*`
//! environment variable and a safe default.

use crate::jobs::DatabaseUrl;
use clap::builder::BoolishValueParser;
use clap::Args;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use crate::webhooks::{CallbackPolicy, WebhookSettings};

/// Default listen address: loopback only, so a bare `cargo run` exposes nothing.
pub const DEFAULT_BIND: &str = "127.0.0.1:8080";
/// Jobs (or studies) waiting for a solver thread before submissions get 503.
pub const DEFAULT_QUEUE_LENGTH: usize = 64;
/// Largest request body other than a DEM file (16 MiB: JSON jobs, studies,
/// and JSON terrains).
pub const DEFAULT_MAX_BODY_BYTES: usize = 16 * 1024 * 1024;
/// Largest DEM file body of `POST /v1/terrains`, after any `Content-Encoding:
/// gzip` is undone (64 MiB: a 1″ SRTM tile is 25.9 MB, a float32 GeoTIFF of
/// 16 M cells 64 MB).
pub const DEFAULT_MAX_UPLOAD_BYTES: usize = 64 * 1024 * 1024;
/// DEM uploads read and decoded at once; more get 503 with Retry-After.
/// One upload at the limits holds at most its body (64 MiB), the decoded
/// raster (16 M cells × 8 B for f64 pixels), the f32 grid (64 MB) and a
/// resampled grid (64 MB): about 320 MiB, within the ~360 MiB the shipped
/// pod leaves for requests in flight.
pub const DEFAULT_MAX_CONCURRENT_UPLOADS: usize = 1;
/// Largest uploaded, resampled or generated terrain (16 million samples =
/// 64 MB of f32): a 1″ SRTM tile (3601² = 13 M) fits, and so does its UTM
/// resampling (the cell grows to fit, see `geo::resample`).
pub const DEFAULT_MAX_DEM_CELLS: usize = 16_000_000;
/// Most objective evaluations one job (or one study run) may use,
/// counted as population × (iterations + 1).
pub const DEFAULT_MAX_EVALUATIONS: u64 = 2_000_000;
/// Wall-clock limit of one job once it runs (s).
pub const DEFAULT_JOB_DEADLINE_SECONDS: u64 = 300;
/// Finished jobs kept before the oldest are forgotten.
pub const DEFAULT_RETAINED_JOBS: usize = 1000;
/// Most algorithm × run tasks one study may have.
pub const DEFAULT_MAX_STUDY_RUNS: usize = 200;
/// Most elevation samples one request may ask for.
pub const DEFAULT_MAX_ELEVATION_SAMPLES: usize = 10_000;

// ---- edge: connection timeouts and the connection cap ----
/// Time a client has to send a whole request head (s), from the connection's
/// accept or the first byte of a keep-alive request: slow senders are cut.
pub const DEFAULT_HEADER_READ_TIMEOUT_SECONDS: u64 = 10;
/// Time a keep-alive connection may wait for its next request (s).
pub const DEFAULT_IDLE_TIMEOUT_SECONDS: u64 = 60;
/// Open connections served at once; further clients wait in the listen backlog.
pub const DEFAULT_MAX_CONNECTIONS: u32 = 1024;

// ops: webhook delivery defaults.
/// Attempts per webhook delivery (the first and its retries).
pub const DEFAULT_WEBHOOK_MAX_ATTEMPTS: u32 = 5;
/// Wait before the first webhook retry (ms); it doubles every retry.
pub const DEFAULT_WEBHOOK_INITIAL_BACKOFF_MS: u64 = 1000;
/// Time limit of one webhook attempt (ms).
pub const DEFAULT_WEBHOOK_TIMEOUT_MS: u64 = 10_000;
/// Deliveries waiting to be sent before new ones are dropped.
pub const DEFAULT_WEBHOOK_QUEUE_LENGTH: usize = 1024;

// ---- store: durable store, shutdown, idempotency, retention ----
/// Where the embedded SQLite store lives by default.
pub const DEFAULT_DATABASE: &str = "data/ridgeline.db";
/// Connections the PostgreSQL store opens at most.
pub const DEFAULT_DATABASE_POOL_SIZE: u32 = crate::jobs::DEFAULT_POOL_SIZE;
/// How long SIGTERM waits for running jobs (and open connections).
pub const DEFAULT_SHUTDOWN_GRACE_SECONDS: u64 = 30;
/// How long an Idempotency-Key is remembered (one day).
pub const DEFAULT_IDEMPOTENCY_WINDOW_SECONDS: u64 = 86_400;
/// How long finished jobs and studies are kept (seven days; 0 = no time limit).
pub const DEFAULT_RETENTION_SECONDS: u64 = 7 * 86_400;

// ---- store: memory and storage budgets, crash loops ----
/// Estimated peak memory of one job or study (MiB). The shipped pod has
/// 1 GiB: two solver threads × 256 MiB, the terrain cache (128 MiB), the
/// process itself and requests in flight (docs/operations.md, "Memory, quotas and crash loops").
pub const DEFAULT_MAX_JOB_MEMORY_MB: u64 = 256;
/// Decoded terrain grids kept in memory (MiB): eight 4 M-cell terrains.
pub const DEFAULT_TERRAIN_CACHE_MB: u64 = 128;
/// Uploaded terrains kept.
pub const DEFAULT_MAX_TERRAINS: usize = 100;
/// Bytes of heights of all uploaded terrains (512 MiB, half the shipped
/// 1 GiB volume: 32 terrains of 4 M cells).
pub const DEFAULT_MAX_TERRAIN_BYTES: u64 = 512 * 1024 * 1024;
/// Times the service may stop while a job runs before the job fails.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 2;
/// A quarter of the queue, of the terrain count and of the terrain bytes:
/// one API key cannot take all of a shared service.
pub const DEFAULT_MAX_QUEUED_PER_KEY: usize = DEFAULT_QUEUE_LENGTH / 4;
pub const DEFAULT_MAX_TERRAINS_PER_KEY: usize = DEFAULT_MAX_TERRAINS / 4;
pub const DEFAULT_MAX_TERRAIN_BYTES_PER_KEY: u64 = DEFAULT_MAX_TERRAIN_BYTES / 4;
/// Seconds a claim on a running run holds unrenewed (`--lease-seconds`).
pub const DEFAULT_LEASE_SECONDS: u64 = 10;

const MIB: u64 = 1024 * 1024;

/// Which store keeps jobs, studies, terrains and idempotency keys.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum StoreKind {
    /// Embedded SQLite file (`--database`): survives restarts.
    #[default]
    Sqlite,
    /// Process memory: lost on restart (tests, throwaway runs).
    Memory,
    /// A PostgreSQL database (`--database-url`): survives restarts.
    Postgres,
}

/// A setting that must not be shown: `Debug` (and so every log of the
/// settings) prints `"***"`; [`Secret::expose`] is the one way to read it.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(String);

impl Secret {
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("\"***\"")
    }
}

impl std::str::FromStr for Secret {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(Secret(s.to_string()))
    }
}

impl From<&str> for Secret {
    fn from(s: &str) -> Self {
        Secret(s.to_string())
    }
}

impl From<String> for Secret {
    fn from(s: String) -> Self {
        Secret(s)
    }
}

/// `ridgeline serve` settings, by topic (`--help` shows one heading each).
#[derive(Clone, Debug, Default, Args)]
pub struct Config {
    #[command(flatten, next_help_heading = "Server")]
    pub server: ServerSettings,
    #[command(flatten, next_help_heading = "Limits")]
    pub limits: LimitSettings,
    #[command(flatten, next_help_heading = "API keys")]
    pub keys: KeySettings,
    #[command(flatten, next_help_heading = "Webhooks")]
    pub webhooks: WebhookConfig,
    #[command(flatten, next_help_heading = "Store")]
    pub store: StoreSettings,
}

/// Listening, solver threads, connections, shutdown and logs.
#[derive(Clone, Debug, Args)]
pub struct ServerSettings {
    /// Address to listen on.
    #[arg(long, env = "RIDGELINE_BIND", default_value = DEFAULT_BIND)]
    pub bind: SocketAddr,
    /// Solver threads (the dedicated rayon pool); default: one per core.
    #[arg(long, env = "RIDGELINE_SOLVER_THREADS")]
    pub solver_threads: Option<usize>,
    /// Jobs and studies that may wait for a solver thread; more get 503.
    #[arg(long, env = "RIDGELINE_QUEUE_LENGTH", default_value_t = DEFAULT_QUEUE_LENGTH)]
    pub queue_length: usize,
    /// Seconds a client has to send a request head (from the accept, or
    /// from the first byte of a keep-alive request); then it is cut off.
    #[arg(long, env = "RIDGELINE_HEADER_READ_TIMEOUT_SECONDS", default_value_t = DEFAULT_HEADER_READ_TIMEOUT_SECONDS,
          value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub header_read_timeout_seconds: u64,
    /// Seconds a keep-alive connection may wait for its next request.
    #[arg(long, env = "RIDGELINE_IDLE_TIMEOUT_SECONDS", default_value_t = DEFAULT_IDLE_TIMEOUT_SECONDS,
          value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub idle_timeout_seconds: u64,
    /// Connections served at once; more wait in the listen backlog.
    #[arg(long, env = "RIDGELINE_MAX_CONNECTIONS", default_value_t = DEFAULT_MAX_CONNECTIONS,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub max_connections: u32,
    /// On SIGTERM/SIGINT: seconds to let running jobs finish (and
    /// connections close) before exiting; unfinished jobs are queued again
    /// for another replica or the next start.
    #[arg(long, env = "RIDGELINE_SHUTDOWN_GRACE_SECONDS", default_value_t = DEFAULT_SHUTDOWN_GRACE_SECONDS)]
    pub shutdown_grace_seconds: u64,
    /// Log format on stderr.
    #[arg(long, env = "RIDGELINE_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// Origins whose browser pages may call the API (CORS), comma-separated
    /// `scheme://host[:port]`, or `*` for any; empty: no CORS headers.
    #[arg(long, env = "RIDGELINE_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
}

impl Default for ServerSettings {
    fn default() -> Self {
        ServerSettings {
            bind: SocketAddr::from(([127, 0, 0, 1], 8080)),
            solver_threads: None,
            queue_length: DEFAULT_QUEUE_LENGTH,
            header_read_timeout_seconds: DEFAULT_HEADER_READ_TIMEOUT_SECONDS,
            idle_timeout_seconds: DEFAULT_IDLE_TIMEOUT_SECONDS,
            max_connections: DEFAULT_MAX_CONNECTIONS,
            shutdown_grace_seconds: DEFAULT_SHUTDOWN_GRACE_SECONDS,
            log_format: LogFormat::Text,
            cors_origins: Vec::new(),
        }
    }
}

/// What one request, job or study may ask for, and the memory and storage budgets.
#[derive(Clone, Debug, Args)]
pub struct LimitSettings {
    /// Largest accepted request body in bytes (all but DEM files); larger ones get 413.
    #[arg(long, env = "RIDGELINE_MAX_BODY_BYTES", default_value_t = DEFAULT_MAX_BODY_BYTES)]
    pub max_body_bytes: usize,
    /// Largest DEM file body of POST /v1/terrains in bytes, counted after
    /// gzip decompression; larger ones get 413.
    #[arg(long, env = "RIDGELINE_MAX_UPLOAD_BYTES", default_value_t = DEFAULT_MAX_UPLOAD_BYTES)]
    pub max_upload_bytes: usize,
    /// DEM uploads read and decoded at once; more get 503 with Retry-After.
    #[arg(long, env = "RIDGELINE_MAX_CONCURRENT_UPLOADS", default_value_t = DEFAULT_MAX_CONCURRENT_UPLOADS,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=64))]
    pub max_concurrent_uploads: usize,
    /// Largest terrain (cols × rows) accepted, resampled or generated.
    #[arg(long, env = "RIDGELINE_MAX_DEM_CELLS", default_value_t = DEFAULT_MAX_DEM_CELLS)]
    pub max_dem_cells: usize,
    /// Evaluation budget of one job or study run: population × (iterations + 1).
    #[arg(long, env = "RIDGELINE_MAX_EVALUATIONS", default_value_t = DEFAULT_MAX_EVALUATIONS)]
    pub max_evaluations: u64,
    /// A running job stops with its best path after this many seconds.
    #[arg(long, env = "RIDGELINE_JOB_DEADLINE_SECONDS", default_value_t = DEFAULT_JOB_DEADLINE_SECONDS)]
    pub job_deadline_seconds: u64,
    /// Most algorithm × run tasks in one study.
    #[arg(long, env = "RIDGELINE_MAX_STUDY_RUNS", default_value_t = DEFAULT_MAX_STUDY_RUNS)]
    pub max_study_runs: usize,
    /// Most samples one elevation request may ask for.
    #[arg(long, env = "RIDGELINE_MAX_ELEVATION_SAMPLES", default_value_t = DEFAULT_MAX_ELEVATION_SAMPLES)]
    pub max_elevation_samples: usize,
    /// Largest estimated peak memory of one job or study (MiB); larger
    /// requests get 422.
    #[arg(long, env = "RIDGELINE_MAX_JOB_MEMORY_MB", default_value_t = DEFAULT_MAX_JOB_MEMORY_MB,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_job_memory_mb: u64,
    /// Memory for decoded terrain grids (MiB), least recently used first out.
    #[arg(long, env = "RIDGELINE_TERRAIN_CACHE_MB", default_value_t = DEFAULT_TERRAIN_CACHE_MB)]
    pub terrain_cache_mb: u64,
    /// Most uploaded terrains kept; more get 507.
    #[arg(long, env = "RIDGELINE_MAX_TERRAINS", default_value_t = DEFAULT_MAX_TERRAINS)]
    pub max_terrains: usize,
    /// Most bytes of heights (4 a cell) of all uploaded terrains; more get 507.
    #[arg(long, env = "RIDGELINE_MAX_TERRAIN_BYTES", default_value_t = DEFAULT_MAX_TERRAIN_BYTES)]
    pub max_terrain_bytes: u64,
    /// A job or study the service stopped (crashed) this many times while it
    /// ran fails instead of running again.
    #[arg(long, env = "RIDGELINE_MAX_ATTEMPTS", default_value_t = DEFAULT_MAX_ATTEMPTS,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub max_attempts: u32,
}

impl Default for LimitSettings {
    fn default() -> Self {
        LimitSettings {
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
            max_upload_bytes: DEFAULT_MAX_UPLOAD_BYTES,
            max_concurrent_uploads: DEFAULT_MAX_CONCURRENT_UPLOADS,
            max_dem_cells: DEFAULT_MAX_DEM_CELLS,
            max_evaluations: DEFAULT_MAX_EVALUATIONS,
            job_deadline_seconds: DEFAULT_JOB_DEADLINE_SECONDS,
            max_study_runs: DEFAULT_MAX_STUDY_RUNS,
            max_elevation_samples: DEFAULT_MAX_ELEVATION_SAMPLES,
            max_job_memory_mb: DEFAULT_MAX_JOB_MEMORY_MB,
            terrain_cache_mb: DEFAULT_TERRAIN_CACHE_MB,
            max_terrains: DEFAULT_MAX_TERRAINS,
            max_terrain_bytes: DEFAULT_MAX_TERRAIN_BYTES,
            max_attempts: DEFAULT_MAX_ATTEMPTS,
        }
    }
}

/// API keys, admin keys and what one key may hold.
#[derive(Clone, Debug, Args)]
pub struct KeySettings {
    /// API keys (bearer tokens), comma-separated; when any key is set
    /// (here or in --api-keys-file) every /v1 route needs one.
    #[arg(
        long,
        env = "RIDGELINE_API_KEYS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    pub api_keys: Vec<Secret>,
    /// File of API keys, one a line (`#` starts a comment).
    #[arg(long, env = "RIDGELINE_API_KEYS_FILE")]
    pub api_keys_file: Option<PathBuf>,
    /// Admin API keys, comma-separated: they see and cancel every key's
    /// jobs, studies and terrains, and no per-key quota holds them.
    #[arg(
        long,
        env = "RIDGELINE_ADMIN_API_KEYS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    pub admin_api_keys: Vec<Secret>,
    /// Jobs and studies one API key may have waiting to start; more get 429.
    #[arg(long, env = "RIDGELINE_MAX_QUEUED_PER_KEY", default_value_t = DEFAULT_MAX_QUEUED_PER_KEY)]
    pub max_queued_per_key: usize,
    /// Uploaded terrains one API key may keep; more get 507.
    #[arg(long, env = "RIDGELINE_MAX_TERRAINS_PER_KEY", default_value_t = DEFAULT_MAX_TERRAINS_PER_KEY)]
    pub max_terrains_per_key: usize,
    /// Bytes of heights one API key's uploaded terrains may take; more get 507.
    #[arg(long, env = "RIDGELINE_MAX_TERRAIN_BYTES_PER_KEY", default_value_t = DEFAULT_MAX_TERRAIN_BYTES_PER_KEY)]
    pub max_terrain_bytes_per_key: u64,
    /// Serve without API keys on a non-loopback address (otherwise refused).
    #[arg(long, env = "RIDGELINE_ALLOW_UNAUTHENTICATED", value_parser = BoolishValueParser::new())]
    pub allow_unauthenticated: bool,
    /// /metrics needs an API key too (when keys are configured).
    #[arg(long, env = "RIDGELINE_METRICS_REQUIRE_KEY", value_parser = BoolishValueParser::new())]
    pub metrics_require_key: bool,
}

impl Default for KeySettings {
    fn default() -> Self {
        KeySettings {
            api_keys: Vec::new(),
            api_keys_file: None,
            admin_api_keys: Vec::new(),
            max_queued_per_key: DEFAULT_MAX_QUEUED_PER_KEY,
            max_terrains_per_key: DEFAULT_MAX_TERRAINS_PER_KEY,
            max_terrain_bytes_per_key: DEFAULT_MAX_TERRAIN_BYTES_PER_KEY,
            allow_unauthenticated: false,
            metrics_require_key: false,
        }
    }
}

/// Webhook signing, allowed hosts and delivery.
#[derive(Clone, Debug, Args)]
pub struct WebhookConfig {
    /// Secret signing webhook deliveries (HMAC-SHA256); webhooks are off without it.
    #[arg(long, env = "RIDGELINE_WEBHOOK_SECRET", hide_env_values = true)]
    pub webhook_secret: Option<Secret>,
    /// Hosts a callback_url may name, comma-separated `host` or `host:port`
    /// (`host` alone allows the scheme's default port only); empty: no callbacks.
    #[arg(long, env = "RIDGELINE_WEBHOOK_ALLOWED_HOSTS", value_delimiter = ',')]
    pub webhook_allowed_hosts: Vec<String>,
    /// Attempts per webhook delivery before giving up.
    #[arg(long, env = "RIDGELINE_WEBHOOK_MAX_ATTEMPTS", default_value_t = DEFAULT_WEBHOOK_MAX_ATTEMPTS)]
    pub webhook_max_attempts: u32,
    /// Wait before the first retry (ms); doubles after every failed attempt.
    #[arg(long, env = "RIDGELINE_WEBHOOK_INITIAL_BACKOFF_MS", default_value_t = DEFAULT_WEBHOOK_INITIAL_BACKOFF_MS)]
    pub webhook_initial_backoff_ms: u64,
    /// Time limit of one delivery attempt (ms).
    #[arg(long, env = "RIDGELINE_WEBHOOK_TIMEOUT_MS", default_value_t = DEFAULT_WEBHOOK_TIMEOUT_MS)]
    pub webhook_timeout_ms: u64,
    /// Webhooks waiting in the outbox to be delivered; more are dropped (and counted).
    #[arg(long, env = "RIDGELINE_WEBHOOK_QUEUE_LENGTH", default_value_t = DEFAULT_WEBHOOK_QUEUE_LENGTH)]
    pub webhook_queue_length: usize,
}

impl Default for WebhookConfig {
    fn default() -> Self {
        WebhookConfig {
            webhook_secret: None,
            webhook_allowed_hosts: Vec::new(),
            webhook_max_attempts: DEFAULT_WEBHOOK_MAX_ATTEMPTS,
            webhook_initial_backoff_ms: DEFAULT_WEBHOOK_INITIAL_BACKOFF_MS,
            webhook_timeout_ms: DEFAULT_WEBHOOK_TIMEOUT_MS,
            webhook_queue_length: DEFAULT_WEBHOOK_QUEUE_LENGTH,
        }
    }
}

/// The durable store, replicas, idempotency and retention.
#[derive(Clone, Debug, Args)]
pub struct StoreSettings {
    /// Where jobs, studies, terrains and idempotency keys are kept.
    #[arg(long = "store", env = "RIDGELINE_STORE", value_enum, default_value_t = StoreKind::Sqlite)]
    pub kind: StoreKind,
    /// The SQLite database file of `--store sqlite` (its directory is created).
    #[arg(long, env = "RIDGELINE_DATABASE", default_value = DEFAULT_DATABASE)]
    pub database: PathBuf,
    /// The PostgreSQL database of `--store postgres`, as a URL
    /// (postgres://user:password@host:5432/db) or key=value pairs; its
    /// schema is created and migrated at start. Never logged with its password.
    #[arg(long, env = "RIDGELINE_DATABASE_URL", hide_env_values = true)]
    pub database_url: Option<DatabaseUrl>,
    /// Most connections `--store postgres` opens (each with a 5 s connect
    /// and a 30 s statement timeout).
    #[arg(long, env = "RIDGELINE_DATABASE_POOL_SIZE", default_value_t = DEFAULT_DATABASE_POOL_SIZE,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub database_pool_size: u32,
    /// This replica's id among the servers sharing one store (the host, pid
    /// and a random part if unset); leases name it.
    #[arg(long, env = "RIDGELINE_REPLICA_ID")]
    pub replica_id: Option<String>,
    /// Seconds a replica's claim on a running run holds without a renewal
    /// (renewed every second): a replica dead this long loses its runs to
    /// the others.
    #[arg(long, env = "RIDGELINE_LEASE_SECONDS", default_value_t = DEFAULT_LEASE_SECONDS,
          value_parser = clap::value_parser!(u64).range(3..=3600))]
    pub lease_seconds: u64,
    /// Seconds an `Idempotency-Key` is remembered.
    #[arg(long, env = "RIDGELINE_IDEMPOTENCY_WINDOW_SECONDS", default_value_t = DEFAULT_IDEMPOTENCY_WINDOW_SECONDS)]
    pub idempotency_window_seconds: u64,
    /// Seconds finished jobs and studies are kept (0: no time limit;
    /// `--retained-jobs` still bounds their number).
    #[arg(long, env = "RIDGELINE_RETENTION_SECONDS", default_value_t = DEFAULT_RETENTION_SECONDS)]
    pub retention_seconds: u64,
    /// Finished jobs and studies kept in the store (oldest forgotten first).
    #[arg(long, env = "RIDGELINE_RETAINED_JOBS", default_value_t = DEFAULT_RETAINED_JOBS)]
    pub retained_jobs: usize,
}

impl Default for StoreSettings {
    fn default() -> Self {
        StoreSettings {
            kind: StoreKind::Sqlite,
            database: PathBuf::from(DEFAULT_DATABASE),
            database_url: None,
            database_pool_size: DEFAULT_DATABASE_POOL_SIZE,
            replica_id: None,
            lease_seconds: DEFAULT_LEASE_SECONDS,
            idempotency_window_seconds: DEFAULT_IDEMPOTENCY_WINDOW_SECONDS,
            retention_seconds: DEFAULT_RETENTION_SECONDS,
            retained_jobs: DEFAULT_RETAINED_JOBS,
        }
    }
}

/// How logs are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object a line (for log collectors).
    Json,
}

/// Parses just the settings (flags absent), so environment variables apply
/// when `serve` is the implicit default command.
#[derive(clap::Parser)]
struct EnvOnly {
    #[command(flatten)]
    config: Config,
}

impl Config {
    /// The settings from `RIDGELINE_*` variables and defaults.
    pub fn from_env() -> Config {
        use clap::Parser;
        match EnvOnly::try_parse_from(["ridgeline"]) {
            Ok(parsed) => parsed.config,
            Err(e) => e.exit(),
        }
    }

    /// Solver threads to start: the setting, or one per core.
    pub fn solver_threads(&self) -> usize {
        self.server
            .solver_threads
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }

    pub fn shutdown_grace(&self) -> Duration {
        Duration::from_secs(self.server.shutdown_grace_seconds)
    }

    pub fn job_deadline(&self) -> Duration {
        Duration::from_secs(self.limits.job_deadline_seconds)
    }

    /// The webhook delivery settings; `None` when webhooks are off (no secret
    /// and no allowed hosts). Allowed hosts without a secret are an error:
    /// deliveries are always signed.
    pub fn webhook_settings(&self) -> Result<Option<WebhookSettings>, String> {
        let config = self;
        let secret = config
            .webhooks
            .webhook_secret
            .as_ref()
            .map(|s| s.expose().trim())
            .filter(|s| !s.is_empty());
        let policy = CallbackPolicy::new(
            config
                .webhooks
                .webhook_allowed_hosts
                .iter()
                .map(String::as_str),
            secret.is_some(),
        )?;
        let Some(secret) = secret else {
            if !config
                .webhooks
                .webhook_allowed_hosts
                .iter()
                .all(|h| h.trim().is_empty())
            {
                return Err(
                    "--webhook-allowed-hosts needs --webhook-secret (RIDGELINE_WEBHOOK_SECRET): \
                     deliveries are always signed"
                        .into(),
                );
            }
            return Ok(None);
        };
        if config.webhooks.webhook_max_attempts == 0 {
            return Err("--webhook-max-attempts must be at least 1".into());
        }
        crate::webhooks::check_secret(secret.as_bytes())?;
        Ok(Some(WebhookSettings {
            secret: secret.as_bytes().to_vec(),
            max_attempts: config.webhooks.webhook_max_attempts,
            initial_backoff: Duration::from_millis(config.webhooks.webhook_initial_backoff_ms),
            timeout: Duration::from_millis(config.webhooks.webhook_timeout_ms.max(1)),
            queue_length: config.webhooks.webhook_queue_length.max(1),
            policy,
        }))
    }

    /// Who this replica is among the servers on one store.
    pub fn replica(&self) -> crate::jobs::ReplicaSettings {
        crate::jobs::ReplicaSettings {
            id: self
                .store
                .replica_id
                .clone()
                .filter(|id| !id.trim().is_empty())
                .unwrap_or_else(crate::jobs::ReplicaSettings::generated_id),
            lease: Duration::from_secs(self.store.lease_seconds),
        }
    }

    /// The limits the job service enforces.
    pub fn service_limits(&self) -> crate::jobs::Limits {
        crate::jobs::Limits {
            max_evaluations: self.limits.max_evaluations,
            max_dem_cells: self.limits.max_dem_cells,
            max_body_bytes: self.limits.max_body_bytes,
            max_upload_bytes: self.limits.max_upload_bytes,
            max_concurrent_uploads: self.limits.max_concurrent_uploads.max(1),
            job_deadline: self.job_deadline(),
            retained_jobs: self.store.retained_jobs,
            max_study_runs: self.limits.max_study_runs,
            max_elevation_samples: self.limits.max_elevation_samples,
            retention: (self.store.retention_seconds > 0)
                .then(|| Duration::from_secs(self.store.retention_seconds)),
            idempotency_window: Duration::from_secs(self.store.idempotency_window_seconds),
            max_job_memory_bytes: self.limits.max_job_memory_mb.saturating_mul(MIB),
            max_attempts: self.limits.max_attempts.max(1),
            terrain_cache_bytes: self.limits.terrain_cache_mb.saturating_mul(MIB),
            max_terrains: self.limits.max_terrains,
            max_terrain_bytes: self.limits.max_terrain_bytes,
            max_queued_per_key: self.keys.max_queued_per_key,
            max_terrains_per_key: self.keys.max_terrains_per_key,
            max_terrain_bytes_per_key: self.keys.max_terrain_bytes_per_key,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::webhooks::MAX_BACKOFF;

    fn settings(config: &Config) -> Option<WebhookSettings> {
        config.webhook_settings().expect("settings")
    }

    #[test]
    fn backoff_doubles_up_to_a_cap() {
        let mut config = Config::default();
        config.webhooks.webhook_secret = Some("s".into());
        config.webhooks.webhook_initial_backoff_ms = 100;
        let s = settings(&config).expect("on");
        assert_eq!(s.backoff(1), Duration::from_millis(100));
        assert_eq!(s.backoff(2), Duration::from_millis(200));
        assert_eq!(s.backoff(4), Duration::from_millis(800));
        assert_eq!(s.backoff(40), MAX_BACKOFF);
    }

    #[test]
    fn hosts_need_a_secret() {
        assert!(settings(&Config::default()).is_none());
        let mut config = Config::default();
        config.webhooks.webhook_allowed_hosts = vec!["127.0.0.1:9000".into()];
        let e = config.webhook_settings().expect_err("unsigned");
        assert!(e.contains("--webhook-secret"), "{e}");
    }

    #[test]
    fn secrets_never_show_in_debug() {
        let mut config = Config::default();
        config.keys.api_keys = vec!["key-one-two".into()];
        config.webhooks.webhook_secret = Some("hmac-secret".into());
        let shown = format!("{config:?}");
        assert!(
            !shown.contains("key-one-two") && !shown.contains("hmac-secret"),
            "{shown}"
        );
        assert!(shown.contains("***"), "{shown}");
        assert_eq!(config.keys.api_keys[0].expose(), "key-one-two");
    }

    #[test]
    fn the_database_password_stays_out_of_debug_output() {
        use clap::Parser;
        let parsed = EnvOnly::try_parse_from([
            "ridgeline",
            "--store",
            "postgres",
            "--database-url",
            "postgres://ridge:hunter2-secret@db.internal:5432/plans",
        ])
        .expect("parses");
        let config = parsed.config;
        assert_eq!(config.store.kind, StoreKind::Postgres);
        assert_eq!(config.store.database_pool_size, DEFAULT_DATABASE_POOL_SIZE);
        let url = config.store.database_url.as_ref().expect("url");
        assert_eq!(url.config().get_password(), Some(&b"hunter2-secret"[..]));
        let shown = format!("{config:?}");
        assert!(!shown.contains("hunter2"), "{shown}");
        assert!(
            shown.contains("postgres://ridge:***@db.internal:5432/plans"),
            "{shown}"
        );
    }
}
