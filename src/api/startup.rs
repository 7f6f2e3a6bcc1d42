//! Building the app (routes + middleware), logging, and the signals that
//! stop it (the composition root is [`super::application`]).

use super::auth::{require_key, AuthPolicy};
use super::body_limit::BodyLimits;
use super::error::ApiError;
use super::AppState;
use crate::config::{Config, LogFormat};
use crate::jobs::{EventFanout, JobEvents, JobService};
use crate::metrics::Metrics;
use crate::webhooks::{CallbackPolicy, WebhookNotifier};
use axum::extract::DefaultBodyLimit;
use axum::http::Request;
use axum::middleware::{from_fn, from_fn_with_state};
use axum::response::{IntoResponse, Response};
use axum::Router;
use std::any::Any;
use std::sync::Arc;
use std::time::Duration;
use tower::util::option_layer;
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::CorsLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use tracing::Level;

/// The routes behind the middleware: request ids (set when absent, echoed
/// on every response, recorded in the request's tracing span), tracing,
/// a last-resort panic catcher answering a 500 problem, metrics, the body
/// limits (`max_body_bytes`, and `max_upload_bytes` for DEM files; a
/// declared length over its limit is refused before the body is read)
/// and API keys; outermost, response compression (gzip or zstd, as the
/// client's `Accept-Encoding` allows) and, when configured, CORS. Also
/// starts webhook delivery when configured.
pub fn app(service: Arc<JobService>, config: &Config, cors: Option<CorsLayer>) -> Router {
    let state = operations(service, config);
    let metrics = Arc::clone(&state.metrics);
    let auth = Arc::new(AuthPolicy::from_config(config));
    let middleware = ServiceBuilder::new()
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request<_>| {
                    let id = req
                        .headers()
                        .get("x-request-id")
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("-");
                    tracing::info_span!(
                        "request",
                        method = %req.method(),
                        path = %req.uri().path(),
                        request_id = %id
                    )
                })
                .on_response(DefaultOnResponse::new().level(Level::INFO)),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(CatchPanicLayer::custom(panic_response));
    super::routes(state)
        .route_layer(from_fn_with_state(auth, require_key))
        .route_layer(from_fn(crate::metrics::tag_route))
        .layer(DefaultBodyLimit::max(config.limits.max_body_bytes))
        .layer(from_fn_with_state(
            BodyLimits {
                body: config.limits.max_body_bytes,
                upload: config.limits.max_upload_bytes,
            },
            super::body_limit::refuse_declared_oversize,
        ))
        .layer(from_fn_with_state(metrics, crate::metrics::track))
        .layer(middleware)
        // tower-http's default predicate leaves event streams, small bodies
        // and images other than SVG alone.
        .layer(CompressionLayer::new().gzip(true).zstd(true))
        .layer(option_layer(cors))
}

/// The handlers' state: metrics and, when configured, webhook delivery,
/// both told by the service when a job or study ends.
fn operations(service: Arc<JobService>, config: &Config) -> AppState {
    let metrics = Arc::new(Metrics::new());
    let mut listeners: Vec<Arc<dyn JobEvents>> = vec![Arc::clone(&metrics) as Arc<dyn JobEvents>];
    let mut callbacks = CallbackPolicy::default();
    match config.webhook_settings() {
        Ok(Some(settings)) => {
            callbacks = settings.policy.clone();
            match WebhookNotifier::start(
                settings,
                Arc::clone(&metrics),
                service.store(),
                service.replica().id.clone(),
            ) {
                Ok(notifier) => listeners.push(Arc::new(notifier)),
                Err(e) => {
                    tracing::error!(error = %e, "webhook delivery could not start: callbacks refused");
                    callbacks = CallbackPolicy::default();
                }
            }
        }
        Ok(None) => {}
        Err(e) => tracing::error!(error = %e, "webhooks misconfigured: callbacks refused"),
    }
    if !service.set_events(Arc::new(EventFanout(listeners))) {
        tracing::warn!("the job service already reports to another app; metrics of jobs go there");
    }
    let uploads = Arc::new(tokio::sync::Semaphore::new(
        service.limits().max_concurrent_uploads.max(1),
    ));
    AppState {
        service,
        metrics,
        callbacks: Arc::new(callbacks),
        uploads,
    }
}

fn panic_response(_: Box<dyn Any + Send + 'static>) -> Response {
    tracing::error!("a request handler panicked");
    ApiError::internal("the request could not be handled").into_response()
}

/// Logs to stderr as text lines, or (`--log-format json`) one JSON object
/// a line with the span fields (request id, method, path) on every event;
/// `RIDGELINE_LOG` filters (e.g. `debug`, `ridgeline=debug,tower_http=info`).
pub fn init_tracing(format: LogFormat) {
    use std::io::IsTerminal;
    use tracing_subscriber::filter::Targets;
    use tracing_subscriber::prelude::*;
    let filter = std::env::var("RIDGELINE_LOG")
        .ok()
        .and_then(|s| s.parse::<Targets>().ok())
        .unwrap_or_else(|| Targets::new().with_default(Level::INFO));
    let registry = tracing_subscriber::registry().with(filter);
    let _ = match format {
        LogFormat::Text => registry
            .with(
                tracing_subscriber::fmt::layer()
                    .with_writer(std::io::stderr)
                    .with_ansi(std::io::stderr().is_terminal()),
            )
            .try_init(),
        LogFormat::Json => registry
            .with(
                tracing_subscriber::fmt::layer()
                    .json()
                    .flatten_event(true)
                    .with_current_span(true)
                    .with_span_list(false)
                    .with_writer(std::io::stderr),
            )
            .try_init(),
    };
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = terminate => {},
    }
    tracing::info!("shutting down: finishing in-flight requests");
}

/// Connections get at least this long to close after the listener closes.
pub const MIN_CONNECTION_GRACE: Duration = Duration::from_secs(1);

/// How often retention removes expired jobs, studies and keys (it also
/// runs whenever a job or study finishes).
pub const RETENTION_SWEEP: Duration = Duration::from_secs(60);

pub(super) async fn retention_sweep(service: Arc<JobService>) {
    let mut every = tokio::time::interval(RETENTION_SWEEP);
    loop {
        every.tick().await;
        let service = Arc::clone(&service);
        // SQLite work is blocking: keep it off the async workers.
        let _ = tokio::task::spawn_blocking(move || service.apply_retention()).await;
    }
}
