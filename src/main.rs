use clap::{Parser, Subcommand};
use ridgeline::api::{self, startup};
use ridgeline::cli::{execute, Cli, Command};
use ridgeline::config::{Config, StoreKind};
use ridgeline::jobs::{
    JobService, MemoryStore, PgOptions, PgStore, SolverPool, SqliteStore, Store,
};
use std::process::ExitCode;
use std::sync::Arc;

/// Ridgeline: safe, short, smooth 3-D UAV paths over real terrain.
/// With no command, runs the HTTP service (`serve`).
#[derive(Debug, Parser)]
#[command(name = "ridgeline", version, about)]
struct Args {
    /// Threads of the rayon pool for `plan` and `study`, and of the solver
    /// pool for `serve` unless `--solver-threads` is given.
    #[arg(long, global = true, env = "RIDGELINE_THREADS")]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Option<Top>,
}

#[derive(Debug, Subcommand)]
enum Top {
    /// Run the HTTP service (the default command).
    Serve(Config),
    /// Print the OpenAPI document (JSON).
    Openapi,
    /// Exit 0 when the local server's /livez answers 200 (container HEALTHCHECK).
    Healthcheck(api::healthcheck::HealthcheckArgs),
    #[command(flatten)]
    Cli(Command),
}

fn main() -> ExitCode {
    let args = Args::parse();
    // `--threads` / RIDGELINE_THREADS also sizes the solver pool unless
    // `--solver-threads` / RIDGELINE_SOLVER_THREADS says otherwise.
    let with_threads = |mut config: Config| {
        config.solver_threads = config.solver_threads.or(args.threads);
        config
    };
    let result = match args.command {
        None => serve(with_threads(Config::from_env())),
        Some(Top::Serve(config)) => serve(with_threads(config)),
        Some(Top::Openapi) => {
            use std::io::Write;
            // Ignore a closed pipe (`ridgeline openapi | head`).
            let _ = writeln!(std::io::stdout(), "{}", api::openapi_json());
            Ok(())
        }
        Some(Top::Healthcheck(check)) => api::healthcheck::run(&check).map_err(Into::into),
        Some(Top::Cli(command)) => execute(Cli {
            threads: args.threads,
            command,
        }),
    };
    // What the memory estimates are checked against (README, "Memory, quotas and crash loops").
    if std::env::var_os("RIDGELINE_REPORT_PEAK_RSS").is_some() {
        if let Some(bytes) = ridgeline::optim::memory::peak_rss_bytes() {
            eprintln!("peak RSS: {bytes} bytes");
        }
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// config → store → pool → service → router (and its listeners) → recovering unfinished work → listen.
fn serve(config: Config) -> Result<(), Box<dyn std::error::Error>> {
    startup::init_tracing(config.log_format);
    api::auth::preflight(&config)?;
    let store: Arc<dyn Store> = match config.store {
        StoreKind::Memory => Arc::new(MemoryStore::default()),
        StoreKind::Sqlite => {
            let store = SqliteStore::open(&config.database)
                .map_err(|e| format!("cannot open the store {}: {e}", config.database.display()))?;
            tracing::info!(database = %config.database.display(), "sqlite store opened");
            Arc::new(store)
        }
        StoreKind::Postgres => {
            let url = config
                .database_url
                .as_ref()
                .ok_or("--store postgres needs --database-url (or RIDGELINE_DATABASE_URL)")?;
            let options = PgOptions {
                pool_size: config.database_pool_size,
                ..PgOptions::default()
            };
            // `url` shows itself without its password.
            let store = PgStore::open(url, &options)
                .map_err(|e| format!("cannot open the store {url:?}: {e}"))?;
            tracing::info!(database = ?url, pool_size = options.pool_size, "postgres store opened");
            Arc::new(store)
        }
    };
    let pool = SolverPool::new(config.solver_threads(), config.queue_length)?;
    let service = JobService::new(store, pool, config.limits());
    // The app first: it sets the listeners (metrics, webhooks) that must
    // hear about recovered work, which may finish at once.
    let app = startup::app(std::sync::Arc::clone(&service), &config);
    let (jobs, studies) = service
        .recover()
        .map_err(|e| format!("cannot recover unfinished jobs: {e}"))?;
    if jobs + studies > 0 {
        tracing::info!(jobs, studies, "queued again after a restart");
    }
    service.apply_retention();
    let stopping = Arc::clone(&service);
    let served = startup::run(&config, service, app);
    // A deliberate stop: runs still going did not crash the service.
    stopping.release_running();
    served
}
