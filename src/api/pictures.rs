//! Pictures as SVG: `/v1/jobs/{id}/map.svg`, `profile.svg`,
//! `convergence.svg`, `/v1/studies/{id}/convergence.svg` and
//! `/v1/terrains/{id}/preview.svg`. Drawing runs off the async runtime.

use super::auth::Authenticated;
use super::error::{ApiError, ApiResult, Problem, ResultProblems};
use super::extract::IdPath;
use super::AppState;
use crate::jobs::{Caller, Job, JobId, StudyId, TerrainId};
use crate::planning::{preset, PlanResult, Scenario};
use crate::plot::{self, Curve, PlotError, SVG_MEDIA_TYPE};
use axum::extract::State;
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// An SVG document as a response.
fn svg_response(svg: String) -> Response {
    let mut response = svg.into_response();
    response.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(SVG_MEDIA_TYPE),
    );
    response
}

/// Draws on a blocking thread (a hillshade touches every output pixel).
async fn draw(
    work: impl FnOnce() -> Result<String, PlotError> + Send + 'static,
) -> ApiResult<Response> {
    match tokio::task::spawn_blocking(work).await {
        Ok(Ok(svg)) => Ok(svg_response(svg)),
        Ok(Err(e)) => Err(ApiError::internal(e.to_string())),
        Err(_) => Err(ApiError::internal("drawing the picture failed")),
    }
}

/// A job and the scenario it flew (see [`job_scenario`]), read off the
/// async workers.
async fn job_with_scenario(
    state: &AppState,
    caller: Caller,
    id: JobId,
) -> ApiResult<(Job, Arc<Scenario>)> {
    state
        .blocking(move |state| {
            let job = state.service.job(&caller, id)?;
            let scenario = job_scenario(state, &caller, &job)?;
            Ok::<_, ApiError>((job, scenario))
        })
        .await
}

/// The scenario a job flew, rebuilt from its recipe in the store (over its
/// terrain, while that is registered), or else its preset.
fn job_scenario(state: &AppState, caller: &Caller, job: &Job) -> ApiResult<Arc<Scenario>> {
    if let Ok(Some(scenario)) = state.service.stored_scenario(job.id) {
        return Ok(scenario);
    }
    let unavailable = || {
        ApiError::conflict(format!(
            "the scenario of job {} is no longer available to draw",
            job.id
        ))
    };
    let p = preset(&job.run.scenario).ok_or_else(unavailable)?;
    let id: TerrainId = p.scenario.terrain.parse().map_err(|_| unavailable())?;
    let terrain = state
        .service
        .terrains()
        .load(caller, &id)
        .map_err(|_| unavailable())?
        .grid;
    Scenario::new(p.scenario, terrain)
        .map(Arc::new)
        .map_err(|_| unavailable())
}

/// The job's result, or 409 while it has none.
fn result_of(job: &mut Job) -> ApiResult<PlanResult> {
    job.result.take().ok_or_else(|| {
        ApiError::conflict(format!(
            "job {} has no result yet (status {}); its pictures need one",
            job.id,
            job.run.status.as_str()
        ))
    })
}

fn job_title(job: &Job, what: &str) -> String {
    format!(
        "{what} — {} ({}, {}, seed {})",
        job.id,
        job.run.scenario,
        job.algorithm.name(),
        job.run.seed
    )
}

/// The plan seen from above.
///
/// Shaded terrain (Horn hillshade, sun at azimuth 315°, altitude 45°, tinted
/// by height), obstacles, start, goal and — once the job has a result —
/// the waypoints and the path (`<polyline id="path">`, one vertex per path
/// point). A queued or running job's map shows the scenario alone.
#[utoipa::path(
    get, path = "/v1/jobs/{id}/map.svg", tag = "pictures",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51")),
    responses(
        (status = 200, description = "The map", content_type = "image/svg+xml", body = String,
         example = json!("<svg xmlns=\"http://www.w3.org/2000/svg\" …>…</svg>")),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job's scenario is no longer available", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn job_map(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
) -> ApiResult<Response> {
    let (mut job, scenario) = job_with_scenario(&state, caller, id).await?;
    let path = job.result.take().map(|r| r.path);
    let title = job_title(&job, "Map");
    draw(move || plot::map_svg(&scenario, path.as_deref(), &title)).await
}

/// The path's altitude against the ground beneath it.
///
/// Over the horizontal distance flown: the path with its waypoints, the
/// ground (as the scenario's profile reads it), ground + minimum
/// clearance and the altitude limits (absolute lines or above-ground curves).
#[utoipa::path(
    get, path = "/v1/jobs/{id}/profile.svg", tag = "pictures",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51")),
    responses(
        (status = 200, description = "The altitude profile", content_type = "image/svg+xml", body = String,
         example = json!("<svg xmlns=\"http://www.w3.org/2000/svg\" …>…</svg>")),
        ResultProblems,
    )
)]
pub async fn job_profile(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
) -> ApiResult<Response> {
    let (mut job, scenario) = job_with_scenario(&state, caller, id).await?;
    let result = result_of(&mut job)?;
    let title = job_title(&job, "Profile");
    draw(move || plot::profile_svg(&scenario, &result.path, &title)).await
}

/// The job's best cost after every iteration.
///
/// A log cost axis when the costs span more than a factor of ten.
#[utoipa::path(
    get, path = "/v1/jobs/{id}/convergence.svg", tag = "pictures",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51")),
    responses(
        (status = 200, description = "The convergence curve", content_type = "image/svg+xml", body = String,
         example = json!("<svg xmlns=\"http://www.w3.org/2000/svg\" …>…</svg>")),
        ResultProblems,
    )
)]
pub async fn job_convergence_svg(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
) -> ApiResult<Response> {
    let mut job = state
        .blocking(move |state| state.service.job(&caller, id))
        .await?;
    let result = result_of(&mut job)?;
    let title = job_title(&job, "Convergence");
    let curve = Curve::of_plan(&result);
    draw(move || plot::convergence_svg(&[curve], &title, "iteration")).await
}

/// The mean convergence curves of every algorithm of a finished study.
///
/// A log cost axis when the costs span more than a factor of ten.
#[utoipa::path(
    get, path = "/v1/studies/{id}/convergence.svg", tag = "pictures",
    params(("id" = String, Path, description = "Study id", example = "study-0193d5e2-6a10-7b2c-8e4f-5c7d9a1b3e62")),
    responses(
        (status = 200, description = "Mean best cost per iteration of each algorithm", content_type = "image/svg+xml", body = String,
         example = json!("<svg xmlns=\"http://www.w3.org/2000/svg\" …>…</svg>")),
        (status = 404, description = "No such study", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The study has no result yet", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn study_convergence_svg(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<StudyId>,
) -> ApiResult<Response> {
    let study = state
        .blocking(move |state| state.service.study(&caller, id))
        .await?;
    let Some(report) = study.result else {
        return Err(ApiError::conflict(format!(
            "study {id} has no result yet (status {})",
            study.run.status.as_str()
        )));
    };
    let title = format!(
        "Mean convergence — {} ({}, {} runs)",
        study.id, report.scenario, report.runs
    );
    draw(move || plot::convergence::study_svg(&report, &title)).await
}

/// A terrain seen from above: hillshade tinted by height, with a colour bar.
#[utoipa::path(
    get, path = "/v1/terrains/{id}/preview.svg", tag = "pictures",
    params(("id" = String, Path, description = "Terrain id", example = "builtin:paper")),
    responses(
        (status = 200, description = "The terrain", content_type = "image/svg+xml", body = String,
         example = json!("<svg xmlns=\"http://www.w3.org/2000/svg\" …>…</svg>")),
        (status = 404, description = "No such terrain", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn terrain_preview(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<TerrainId>,
) -> ApiResult<Response> {
    let loaded = state
        .blocking(move |state| state.service.terrains().load(&caller, &id))
        .await?;
    let title = format!("Terrain {} ({})", loaded.record.id, loaded.grid.name());
    draw(move || plot::terrain_svg(&loaded.grid, &title)).await
}
