//! `POST /v1/evaluations`: score a given path without optimizing.

use super::auth::Authenticated;
use super::error::{ApiError, ApiResult, SubmitProblems};
use super::extract::ApiJson;
use super::input;
use super::types::ScenarioInput;
use super::AppState;
use crate::planning::{evaluate_given_path, PathReport};
use axum::extract::State;
use axum::Json;
use serde::Deserialize;
use utoipa::ToSchema;

/// A scenario (preset name or definition, any profile) and a path in its
/// coordinates.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "scenario": "paper-s1",
    "path": [[100, 500, 100], [300, 520, 220], [500, 100, 300]]
}))]
pub struct EvaluationRequest {
    #[schema(value_type = ScenarioInput)]
    pub scenario: serde_json::Value,
    /// Start, waypoints and goal as [x, y, z]; the ends must be the
    /// scenario's start and goal, the waypoint count is free (0–64).
    #[schema(schema_with = super::types::point_list_schema)]
    pub path: Vec<[f64; 3]>,
}

/// Score a path: cost breakdown, metrics, feasibility and violated constraints.
///
/// For checking a hand-drawn or previously flown route against a scenario;
/// nothing is queued, the answer comes at once.
#[utoipa::path(
    post, path = "/v1/evaluations", tag = "evaluations",
    request_body(content = EvaluationRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "The path's report", body = PathReport),
        SubmitProblems,
    )
)]
pub async fn evaluate(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    ApiJson(req): ApiJson<EvaluationRequest>,
) -> ApiResult<Json<PathReport>> {
    // Reading the terrain and walking the path are blocking work.
    let report = state
        .blocking(move |state| {
            let resolved = input::scenario(state, &caller, req.scenario)?;
            evaluate_given_path(&resolved.scenario, &req.path).map_err(ApiError::validation)
        })
        .await?;
    Ok(Json(report))
}
