//! `GET /metrics`: Prometheus scrape endpoint.

use super::AppState;
use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;

/// Metrics in the Prometheus / OpenMetrics text format.
///
/// HTTP requests and latency by route template and status, jobs by state,
/// queue depth, running tasks, run durations and evaluations, objective
/// evaluations (counter and recent rate), webhook deliveries by outcome,
/// build info. Open unless the server runs with `--metrics-require-key`
/// (then it needs the bearer API key like `/v1`).
#[utoipa::path(
    get, path = "/metrics", tag = "operations",
    responses(
        (status = 200, description = "The exposition",
         content_type = "application/openmetrics-text; version=1.0.0; charset=utf-8", body = String,
         example = "# HELP ridgeline_queue_depth Jobs, studies and started studies' runs waiting for a solver thread.\n# TYPE ridgeline_queue_depth gauge\nridgeline_queue_depth 0\n# EOF\n"),
        (status = 401, description = "Missing or wrong API key (only with --metrics-require-key)",
         body = super::error::Problem, content_type = "application/problem+json",
         headers(("WWW-Authenticate" = String, description = "`Bearer realm=\"ridgeline\"`"))),
    )
)]
pub async fn metrics(State(state): State<AppState>) -> impl IntoResponse {
    let metrics = std::sync::Arc::clone(&state.metrics);
    let service = std::sync::Arc::clone(&state.service);
    // Counting the store's jobs is blocking work: keep it off the reactor.
    let body = tokio::task::spawn_blocking(move || metrics.render(&service))
        .await
        .unwrap_or_default();
    ([(header::CONTENT_TYPE, crate::metrics::CONTENT_TYPE)], body)
}
