//! The composition root, shared by `main` and the integration tests'
//! in-process server: config → store → solver pool → job service → app
//! (and its listeners) → recovery of unfinished work → retention → a bound
//! listener. [`Application::run_until_stopped`] serves it and shuts down
//! gracefully, so the tests run the production wiring.

use super::server::{serve, ConnectionLimits};
use super::startup::{self, retention_sweep, MIN_CONNECTION_GRACE};
use crate::config::{Config, StoreKind};
use crate::jobs::{JobService, MemoryStore, PgOptions, PgStore, SolverPool, SqliteStore, Store};
use axum::Router;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::net::TcpListener;

/// What may go wrong building or serving the application.
pub type AppError = Box<dyn std::error::Error + Send + Sync>;

/// A service ready to serve: its work recovered, its listener bound.
pub struct Application {
    config: Config,
    service: Arc<JobService>,
    app: Router,
    listener: TcpListener,
}

impl Application {
    /// Builds everything `config` describes and binds `config.server.bind` (port 0
    /// picks a free port, see [`Application::local_addr`]).
    pub async fn build(config: Config) -> Result<Application, AppError> {
        super::auth::preflight(&config)?;
        let cors = super::cors::layer(&config.server.cors_origins)?;
        let store = open_store(&config)?;
        let pool = SolverPool::new(config.solver_threads(), config.server.queue_length)?;
        let service = JobService::new(store, pool, config.service_limits(), config.replica());
        // The app first: it sets the listeners (metrics, webhooks) that must
        // hear about recovered work, which may finish at once.
        let app = startup::app(Arc::clone(&service), &config, cors);
        // Bound before recovery: a start that cannot listen has started no
        // recovered run (each start counts against a run's attempts).
        let listener = TcpListener::bind(config.server.bind)
            .await
            .map_err(|e| format!("cannot listen on {}: {e}", config.server.bind))?;
        let recovering = Arc::clone(&service);
        let recovered = tokio::task::spawn_blocking(move || {
            let recovered = recovering.recover()?;
            recovering.apply_retention();
            Ok::<_, crate::jobs::StoreError>(recovered)
        })
        .await?
        .map_err(|e| format!("cannot recover unfinished jobs: {e}"))?;
        if recovered.requeued + recovered.ended > 0 {
            tracing::info!(
                requeued = recovered.requeued,
                ended = recovered.ended,
                "runs a stopped server was running, queued again or ended"
            );
        }
        service
            .start()
            .map_err(|e| format!("cannot start the scheduler: {e}"))?;
        tracing::info!(replica = %service.replica().id, "claiming queued work");
        Ok(Application {
            config,
            service,
            app,
            listener,
        })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    pub fn service(&self) -> &Arc<JobService> {
        &self.service
    }

    /// Serves until `stop` completes, then shuts down within
    /// `config.shutdown_grace()`:
    ///
    /// 1. the service takes no new jobs or studies (503 `shutting-down` with
    ///    Retry-After) and reports not ready, while reads go on being served;
    /// 2. running jobs and studies may finish until the grace period ends
    ///    (no queued one starts); it ends early once none runs;
    /// 3. the listener closes and open connections (event streams) get what
    ///    is left of the grace period, at least [`MIN_CONNECTION_GRACE`];
    /// 4. runs still going are given back their attempt (a deliberate stop
    ///    is no crash) and queued again, never `failed` or `cancelled`
    ///    (unless their cancellation was asked for): another replica, or
    ///    the next start, runs them again with the same result.
    pub async fn run_until_stopped(
        self,
        stop: impl Future<Output = ()> + Send + 'static,
    ) -> Result<(), AppError> {
        let Application {
            config,
            service,
            app,
            listener,
        } = self;
        tracing::info!(
            address = %listener.local_addr()?,
            solver_threads = config.solver_threads(),
            queue_length = config.server.queue_length,
            max_connections = config.server.max_connections,
            header_read_timeout_seconds = config.server.header_read_timeout_seconds,
            idle_timeout_seconds = config.server.idle_timeout_seconds,
            "ridgeline listening"
        );
        let sweeper = tokio::spawn(retention_sweep(Arc::clone(&service)));
        let (close, closed) = tokio::sync::oneshot::channel::<()>();
        let (deadline_tx, deadline_rx) = tokio::sync::oneshot::channel::<Instant>();
        tokio::spawn(drain(
            Arc::clone(&service),
            config.shutdown_grace(),
            stop,
            deadline_tx,
            close,
        ));
        let server = serve(
            listener,
            app,
            ConnectionLimits::from_config(&config),
            async move {
                let _ = closed.await;
            },
        );
        tokio::pin!(server);
        let served = tokio::select! {
            served = &mut server => served,
            deadline = deadline_rx => {
                let deadline = deadline.unwrap_or_else(|_| Instant::now());
                match tokio::time::timeout_at(deadline.into(), &mut server).await {
                    Ok(served) => served,
                    Err(_) => {
                        tracing::warn!("closing the remaining connections");
                        Ok(())
                    }
                }
            }
        };
        sweeper.abort();
        let releasing = Arc::clone(&service);
        tokio::task::spawn_blocking(move || releasing.release_running()).await?;
        tracing::info!("ridgeline stopped");
        served.map_err(Into::into)
    }
}

/// After `stop`: refuse new work, let running work finish within `grace`,
/// then tell the server when to give up on open connections and close the
/// listener.
async fn drain(
    service: Arc<JobService>,
    grace: Duration,
    stop: impl Future<Output = ()>,
    deadline_tx: tokio::sync::oneshot::Sender<Instant>,
    close: tokio::sync::oneshot::Sender<()>,
) {
    stop.await;
    let deadline = Instant::now() + grace;
    service.begin_shutdown();
    tracing::info!(
        grace_seconds = grace.as_secs(),
        "shutting down: no new jobs; letting running jobs finish"
    );
    while !service.is_idle() && Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    if service.is_idle() {
        tracing::info!("no job running: closing the listener");
    } else {
        tracing::warn!(
            "grace period over: unfinished jobs are queued again for another replica or the next start"
        );
    }
    let _ = deadline_tx.send(deadline.max(Instant::now() + MIN_CONNECTION_GRACE));
    let _ = close.send(());
}

/// The store `config` names.
fn open_store(config: &Config) -> Result<Arc<dyn Store>, AppError> {
    Ok(match config.store.kind {
        StoreKind::Memory => Arc::new(MemoryStore::default()),
        StoreKind::Sqlite => {
            let store = SqliteStore::open(&config.store.database).map_err(|e| {
                format!(
                    "cannot open the store {}: {e}",
                    config.store.database.display()
                )
            })?;
            tracing::info!(database = %config.store.database.display(), "sqlite store opened");
            Arc::new(store)
        }
        StoreKind::Postgres => {
            let url = config
                .store
                .database_url
                .as_ref()
                .ok_or("--store postgres needs --database-url (or RIDGELINE_DATABASE_URL)")?;
            let options = PgOptions {
                pool_size: config.store.database_pool_size,
                ..PgOptions::default()
            };
            // `url` shows itself without its password.
            let store = PgStore::open(url, &options)
                .map_err(|e| format!("cannot open the store {url:?}: {e}"))?;
            tracing::info!(database = ?url, pool_size = options.pool_size, "postgres store opened");
            Arc::new(store)
        }
    })
}
