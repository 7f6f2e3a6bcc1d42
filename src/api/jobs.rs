//! `/v1/jobs`: submit, read, list, cancel, path, convergence (events are
//! in `job_events.rs`).

use super::auth::Authenticated;
use super::error::{ApiError, ApiResult, Problem, ResultProblems, SubmitProblems};
use super::extract::{ApiQuery, IdPath, KeyedJson};
use super::input;
use super::types::{
    ConvergenceQuery, ConvergenceResponse, JobDetail, JobQuery, JobRequest, ListQuery, PathQuery,
    PathResponse,
};
use super::AppState;
use crate::export::{ExportFormat, Mission};
use crate::jobs::{Caller, Job, JobId, JobView, NewJob, Page};
use crate::optim::ConvergencePoint;
use axum::extract::State;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;

/// `201`/`202` with `Location` and the body.
pub fn created<T: serde::Serialize>(status: StatusCode, location: String, body: T) -> Response {
    let mut response = (status, Json(body)).into_response();
    if let Ok(value) = HeaderValue::from_str(&location) {
        response.headers_mut().insert(header::LOCATION, value);
    }
    response
}

/// Submit a planning job.
///
/// The job is validated (scenario, algorithm, budget against the
/// configured limits), queued and answered at once with 202; it runs on the
/// solver pool. Poll `Location`, or follow `/v1/jobs/{id}/events`.
#[utoipa::path(
    post, path = "/v1/jobs", tag = "jobs",
    request_body(content = JobRequest, content_type = "application/json"),
    params(("Idempotency-Key" = Option<String>, Header, pattern = r"^[!-~]{1,255}$",
            example = "fleet-7-leg-3-2026-12-14",
            description = "Names the submission (1-255 visible ASCII characters): repeating the \
                           same request (same JSON, whatever its formatting or key order) with \
                           the same key within the idempotency window returns the job it made \
                           (same id, 202, Location) instead of queueing another, also across \
                           restarts; a different request under the key is a 422")),
    responses(
        (status = 202, description = "Queued (or, for a repeated Idempotency-Key, the job it made)", body = JobView,
         headers(("Location" = String, description = "/v1/jobs/{id}")),
         links(
             ("status" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
             ("path" = (operation_id = "job_path", parameters(("id" = "$response.body#/id")))),
             ("convergence" = (operation_id = "job_convergence", parameters(("id" = "$response.body#/id")))),
             ("events" = (operation_id = "job_events", parameters(("id" = "$response.body#/id")))),
             ("cancel" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
             ("map" = (operation_id = "job_map", parameters(("id" = "$response.body#/id")))),
             ("profile" = (operation_id = "job_profile", parameters(("id" = "$response.body#/id")))),
             ("convergence_svg" = (operation_id = "job_convergence_svg", parameters(("id" = "$response.body#/id"))))
         )),
        SubmitProblems,
    )
)]
pub async fn create_job(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    body: KeyedJson<JobRequest>,
) -> ApiResult<Response> {
    let req = body.value;
    let resolved = input::plan_scenario(&state, &caller, req.scenario, body.key.is_some()).await?;
    let algorithm = input::algorithm(req.algorithm, "/algorithm")?;
    let callback_url = input::callback_url(&state, req.callback_url)?;
    let mut new = NewJob {
        run: input::new_run(
            resolved,
            req.population,
            req.iterations,
            req.seed,
            req.label,
        )?,
        algorithm,
    };
    new.run.callback_url = callback_url;
    new.run.initialization = req.initialization.unwrap_or_default();
    new.run.polish = req.polish.unwrap_or(true);
    let key = body.key.clone();
    let (job, replayed) = state
        .blocking(move |state| {
            let key = key.as_ref().map(|(k, f)| (k.as_str(), f.as_str()));
            state.service.submit(&caller, key, new)
        })
        .await?;
    if replayed {
        tracing::info!(job = %job.id, "job submission replayed (Idempotency-Key)");
    } else {
        tracing::info!(job = %job.id, algorithm = job.algorithm.name(), "job queued");
    }
    Ok(created(
        StatusCode::ACCEPTED,
        format!("/v1/jobs/{}", job.id),
        JobView::from(job),
    ))
}

/// List jobs, newest first.
///
/// The caller's own jobs (every job for an admin key, or on a server
/// without keys), without their results; `next_cursor` fetches the next
/// page.
#[utoipa::path(
    get, path = "/v1/jobs", tag = "jobs", params(ListQuery),
    responses(
        (status = 200, description = "A page of jobs (without results)", body = Page<JobView>),
        (status = 400, description = "Bad query", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_jobs(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> ApiResult<Json<Page<JobView>>> {
    let (limit, cursor) = input::page(q.limit, q.cursor.as_deref())?;
    let status = q.status;
    let page = state
        .blocking(move |state| state.service.list_jobs(&caller, status, cursor, limit))
        .await?;
    Ok(Json(page.map(JobView::from)))
}

/// A job: status, timestamps, progress and, when done, the result.
///
/// On a geo-referenced terrain the job also carries `path_wgs84`: the
/// result's path as WGS 84 [lon, lat, alt] (alt above mean sea level as
/// the DEM gives it), next to the result's local `path`.
#[utoipa::path(
    get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51"), JobQuery),
    responses(
        (status = 200, description = "The job (its result without the convergence curve unless `include=convergence`)", body = JobDetail),
        (status = 400, description = "Malformed query (e.g. `include` given twice)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unknown `include` value", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job: never submitted, or finished longer ago than the retention (`--retention-seconds`, `--retained-jobs`) and removed", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_job(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
    ApiQuery(q): ApiQuery<JobQuery>,
) -> ApiResult<Json<JobDetail>> {
    let with_convergence = includes_convergence(q.include.as_deref())?;
    let view = state
        .blocking(move |state| {
            let job = state.service.job(&caller, id)?;
            let path_wgs84 = job.result.as_ref().and_then(|result| {
                // The metadata says whether there are coordinates before any
                // heights are loaded.
                state
                    .service
                    .terrains()
                    .get(&caller, &job.run.terrain)
                    .ok()?
                    .geo?;
                let loaded = state
                    .service
                    .terrains()
                    .load(&caller, &job.run.terrain)
                    .ok()?;
                let frame = loaded.record.geo.as_ref()?;
                Mission::new(&job.id.to_string(), result, Some(&loaded.grid), Some(frame))
                    .ok()?
                    .wgs84()
            });
            let job = if with_convergence {
                JobView::with_convergence(job)
            } else {
                JobView::from(job)
            };
            Ok::<_, ApiError>(JobDetail { job, path_wgs84 })
        })
        .await?;
    Ok(Json(view))
}

/// Whether `?include=` asks for the convergence curve (the one part a job
/// document leaves out).
fn includes_convergence(include: Option<&str>) -> ApiResult<bool> {
    match include {
        None => Ok(false),
        Some("convergence") => Ok(true),
        Some(other) => Err(ApiError::invalid(
            "include",
            format!("must be convergence (the one part a job document can include), got {other:?}"),
        )),
    }
}

/// Cancel a job.
///
/// A queued job is cancelled at once; a running one stops within one
/// iteration and keeps its best path so far (status `cancelled`, stop
/// reason `cancelled`).
#[utoipa::path(
    delete, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51")),
    responses(
        (status = 202, description = "Cancellation requested (or done, for a queued job)", body = JobView),
        (status = 404, description = "No such job (never submitted, or removed after the retention)", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has already finished", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel_job(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
) -> ApiResult<(StatusCode, Json<JobView>)> {
    let job = state
        .blocking(move |state| state.service.cancel_job(&caller, id))
        .await?;
    tracing::info!(job = %job.id, "job cancellation requested");
    Ok((StatusCode::ACCEPTED, Json(JobView::from(job))))
}

async fn finished_job(
    state: &AppState,
    caller: &Caller,
    id: JobId,
) -> ApiResult<(Job, crate::planning::PlanResult)> {
    let caller = caller.clone();
    let mut job = state
        .blocking(move |state| state.service.job(&caller, id))
        .await?;
    match job.result.take() {
        Some(result) => Ok((job, result)),
        None => Err(ApiError::conflict(format!(
            "job {id} has no result (status {})",
            job.run.status.as_str()
        ))),
    }
}

/// The planned path of a finished job, as JSON or as a mission file.
///
/// `format=json` (default): the path in local coordinates and, for a
/// geo-referenced terrain, in WGS 84 too. `geojson`, `qgc` (QGroundControl
/// `.plan`), `kml` and `csv` are downloads (`Content-Disposition:
/// attachment; filename="ID.plan"` with ID the job id, etc., so `curl -OJ` saves them);
/// geojson, qgc and kml need longitude/latitude and answer 409 for a
/// local-only terrain. Every altitude is absolute, above mean sea level as
/// the DEM gives it (orthometric, not ellipsoidal).
#[utoipa::path(
    get, path = "/v1/jobs/{id}/path", tag = "jobs",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51"), PathQuery),
    responses(
        (status = 200, description = "The best path (JSON), or a mission file",
         headers(("Content-Disposition" = String, description = "attachment; filename=\"ID.EXT\" (ID: the job id) for the file formats")),
         content(
            (PathResponse = "application/json"),
            (Object = "application/geo+json"),
            (String = "application/vnd.google-earth.kml+xml"),
            (String = "text/csv"),
         )),
        (status = 400, description = "Malformed query (e.g. `format` given twice)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unknown format", body = Problem, content_type = "application/problem+json",
         example = json!({"type": "urn:ridgeline:problem:validation", "title": "Invalid request", "status": 422,
                          "detail": "1 field is invalid: format: must be one of json, geojson, qgc, kml, csv",
                          "errors": [{"pointer": "format", "message": "must be one of json, geojson, qgc, kml, csv"}]})),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "No result yet, or a format that needs coordinates on a local-only terrain",
         body = Problem, content_type = "application/problem+json",
         example = json!({"type": "urn:ridgeline:problem:conflict", "title": "Conflict", "status": 409,
                          "detail": "terrain builtin:paper has no coordinate reference system, so format qgc (which needs longitude/latitude) cannot be made; use json or csv"})),
    )
)]
pub async fn job_path(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
    ApiQuery(q): ApiQuery<PathQuery>,
) -> ApiResult<Response> {
    let format = match q.format.as_deref() {
        None => ExportFormat::Json,
        Some(name) => ExportFormat::from_name(name).ok_or_else(|| {
            ApiError::invalid(
                "format",
                format!("must be one of {}", ExportFormat::NAMES.join(", ")),
            )
        })?,
    };
    let (job, result) = finished_job(&state, &caller, id).await?;
    let terrain = job.run.terrain.clone();
    let record = state
        .blocking(move |state| state.service.terrains().load(&caller, &terrain))
        .await
        .ok();
    let mission = Mission::new(
        &job.id.to_string(),
        &result,
        record.as_ref().map(|r| &*r.grid),
        record.as_ref().and_then(|r| r.record.geo.as_ref()),
    )
    .map_err(|e| ApiError::internal(format!("cannot convert the path to WGS 84: {e}")))?;
    if format == ExportFormat::Json {
        return Ok(Json(PathResponse {
            job: job.id,
            status: job.run.status,
            stop_reason: result.stop_reason,
            cost: result.report.breakdown.total,
            feasible: result.report.feasibility.feasible,
            path_wgs84: mission.wgs84(),
            crs: mission.frame.clone(),
            path: result.path,
        })
        .into_response());
    }
    let Some(body) = mission.render(format) else {
        let terrain = &job.run.terrain;
        let why = if record.is_none() {
            format!("terrain {terrain} is no longer registered")
        } else {
            format!("terrain {terrain} has no coordinate reference system")
        };
        return Err(ApiError::conflict(format!(
            "{why}, so format {} (which needs longitude/latitude) cannot be made; use json or csv",
            format.extension_name()
        )));
    };
    let disposition = format!("attachment; filename=\"{}.{}\"", job.id, format.extension());
    let mut response = body.into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(format.content_type()),
    );
    if let Ok(value) = HeaderValue::from_str(&disposition) {
        headers.insert(header::CONTENT_DISPOSITION, value);
    }
    Ok(response)
}

/// Most points `?points=` may ask for.
const MAX_CURVE_POINTS: usize = 1_000_000;

/// The convergence curve of a finished job.
///
/// The best cost after initialisation (iteration 0) and after every
/// iteration; 409 while the job has no result.
///
/// `?points=N` thins a long curve to N points evenly spaced by iteration
/// (the first and the last always among them).
#[utoipa::path(
    get, path = "/v1/jobs/{id}/convergence", tag = "jobs",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51"), ConvergenceQuery),
    responses(
        (status = 200, description = "Best cost per iteration", body = ConvergenceResponse),
        (status = 400, description = "Malformed query (e.g. `points` not a number)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "`points` below 2 or above 1000000", body = Problem, content_type = "application/problem+json"),
        ResultProblems,
    )
)]
pub async fn job_convergence(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
    ApiQuery(q): ApiQuery<ConvergenceQuery>,
) -> ApiResult<Json<ConvergenceResponse>> {
    if let Some(points) = q.points {
        if !(2..=MAX_CURVE_POINTS).contains(&points) {
            return Err(ApiError::invalid(
                "points",
                format!("must be from 2 to {MAX_CURVE_POINTS}, got {points}"),
            ));
        }
    }
    let (job, result) = finished_job(&state, &caller, id).await?;
    let convergence = match q.points {
        Some(points) => ConvergencePoint::evenly_spaced(&result.convergence, points),
        None => result.convergence,
    };
    Ok(Json(ConvergenceResponse {
        job: job.id,
        status: job.run.status,
        convergence,
    }))
}
