//! Catalogue and operations endpoints.

use super::error::ApiError;
use super::types::Health;
use super::AppState;
use crate::optim::{catalogue, AlgorithmInfo};
use crate::planning::{presets, ScenarioPreset};
use axum::extract::State;
use axum::http::{StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::Json;

/// The optimizers with their parameters, defaults, ranges and references.
///
/// Each entry's `name` is what a job's `algorithm` (or a study's
/// `algorithms`) takes, alone or as `{"name": …}` with any of the listed
/// parameters; parameters left out take the defaults shown.
#[utoipa::path(
    get, path = "/v1/algorithms", tag = "catalogue",
    responses((status = 200, description = "Every algorithm", body = Vec<AlgorithmInfo>))
)]
pub async fn algorithms() -> Json<Vec<AlgorithmInfo>> {
    Json(catalogue())
}

/// The scenario presets with their full definitions and default budgets.
///
/// A preset's `name` can stand for its `scenario` in a job, study or
/// evaluation; its `population` and `iterations` are the defaults of a
/// request that names the preset and gives none.
#[utoipa::path(
    get, path = "/v1/scenarios", tag = "catalogue",
    responses((status = 200, description = "Every preset", body = Vec<ScenarioPreset>))
)]
pub async fn scenarios() -> Json<Vec<ScenarioPreset>> {
    Json(presets())
}

/// Liveness: the process answers.
///
/// Always `200 {"status": "ok"}` while the server runs; it reads neither
/// the store nor the pool (see `/readyz` for that).
#[utoipa::path(
    get, path = "/livez", tag = "operations",
    responses((status = 200, description = "Alive", body = Health))
)]
pub async fn livez() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        pool: None,
    })
}

/// Readiness: the store answers, the pool has threads, no shutdown is under way.
///
/// After SIGTERM it answers 503 while running jobs finish, so a load
/// balancer stops sending work.
#[utoipa::path(
    get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready", body = Health),
        (status = 503, description = "Not ready, or shutting down", body = Health),
    )
)]
pub async fn readyz(State(state): State<AppState>) -> Response {
    let ready = state
        .blocking(|state| Ok::<_, ApiError>(state.service.is_ready()))
        .await
        .unwrap_or(false);
    let health = Health {
        status: if ready { "ok" } else { "unavailable" }.into(),
        pool: Some(state.service.pool_stats()),
    };
    let status = if ready {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (status, Json(health)).into_response()
}

/// Unknown routes: a 404 problem, not an empty body.
pub async fn not_found(uri: Uri) -> ApiError {
    ApiError::not_found(format!("no route {}", uri.path()))
}

/// Known route, wrong method.
pub async fn method_not_allowed(uri: Uri) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method-not-allowed",
        "Method not allowed",
        format!("{} does not support this method", uri.path()),
    )
}
