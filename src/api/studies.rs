//! `/v1/studies`: algorithms × seeded runs on one scenario.

use super::auth::Authenticated;
use super::error::{ApiError, ApiResult, Problem, SubmitProblems};
use super::extract::{ApiQuery, IdPath, KeyedJson};
use super::input;
use super::jobs::created;
use super::types::{ListQuery, StudyBudgetKind, StudyRequest};
use super::AppState;
use crate::jobs::{NewStudy, Page, StudyBudget, StudyId, StudyView};
use crate::optim::AlgorithmSpec;
use crate::planning::Symmetry;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::Json;

/// Runs per algorithm when the request gives none.
pub const DEFAULT_RUNS: usize = 10;

/// Submit a study.
///
/// Every algorithm × run is a task on the solver pool; the finished study
/// holds the same table as `ridgeline study --format json` (best, mean,
/// std, median, worst, feasible runs, evaluations, time, mean convergence).
#[utoipa::path(
    post, path = "/v1/studies", tag = "studies",
    request_body(content = StudyRequest, content_type = "application/json"),
    params(("Idempotency-Key" = Option<String>, Header, pattern = r"^[!-~]{1,255}$",
            example = "fleet-7-study-2026-12-14",
            description = "Names the submission (1-255 visible ASCII characters): repeating the \
                           same request (same JSON, whatever its formatting or key order) with \
                           the same key within the idempotency window returns the study it made \
                           (same id, 202, Location) instead of queueing another, also across \
                           restarts; a different request under the key is a 422")),
    responses(
        (status = 202, description = "Queued (or, for a repeated Idempotency-Key, the study it made)", body = StudyView,
         headers(("Location" = String, description = "/v1/studies/{id}")),
         links(
             ("status" = (operation_id = "get_study", parameters(("id" = "$response.body#/id")))),
             ("convergence_svg" = (operation_id = "study_convergence_svg", parameters(("id" = "$response.body#/id")))),
             ("cancel" = (operation_id = "cancel_study", parameters(("id" = "$response.body#/id"))))
         )),
        SubmitProblems,
    )
)]
pub async fn create_study(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    body: KeyedJson<StudyRequest>,
) -> ApiResult<Response> {
    let req = body.value;
    let resolved = input::plan_scenario(&state, &caller, req.scenario, body.key.is_some()).await?;
    let algorithms = match req.algorithms {
        None => AlgorithmSpec::PAPER_NAMES
            .iter()
            .filter_map(|n| AlgorithmSpec::from_name(n))
            .collect(),
        Some(list) if list.is_empty() => {
            return Err(ApiError::invalid(
                "/algorithms",
                "must name at least one algorithm",
            ))
        }
        Some(list) => list
            .into_iter()
            .enumerate()
            .map(|(i, v)| input::algorithm(Some(v), &format!("/algorithms/{i}")))
            .collect::<ApiResult<Vec<_>>>()?,
    };
    let runs = req.runs.unwrap_or(DEFAULT_RUNS);
    if runs == 0 {
        return Err(ApiError::invalid("/runs", "must be at least 1, got 0"));
    }
    let callback_url = input::callback_url(&state, req.callback_url)?;
    let mut new = NewStudy {
        run: input::new_run(
            resolved,
            req.population,
            req.iterations,
            req.seed,
            req.label,
        )?,
        algorithms,
        runs,
        budget: study_budget(req.budget, req.evaluations, req.budgets)?,
        instances: req.instances,
        reference: req.reference,
        symmetries: req.symmetries.unwrap_or_else(Symmetry::identity_only),
    };
    new.run.initialization = req.initialization.unwrap_or_default();
    new.run.polish = req.polish.unwrap_or(false);
    new.run.callback_url = callback_url;
    let key = body.key.clone();
    let (study, replayed) = state
        .blocking(move |state| {
            let key = key.as_ref().map(|(k, f)| (k.as_str(), f.as_str()));
            state.service.submit(&caller, key, new)
        })
        .await?;
    if replayed {
        tracing::info!(study = %study.id, "study submission replayed (Idempotency-Key)");
    } else {
        tracing::info!(study = %study.id, runs = study.progress.total_runs, "study queued");
    }
    Ok(created(
        StatusCode::ACCEPTED,
        format!("/v1/studies/{}", study.id),
        StudyView::from(study),
    ))
}

/// The request's budget: equal evaluations unless it asks for the
/// paper's iterations, at the evaluations or budgets it lists.
fn study_budget(
    kind: Option<StudyBudgetKind>,
    evaluations: Option<u64>,
    budgets: Option<Vec<u64>>,
) -> ApiResult<StudyBudget> {
    match (
        kind.unwrap_or(StudyBudgetKind::Evaluations),
        evaluations,
        budgets,
    ) {
        (_, Some(_), Some(_)) => Err(ApiError::invalid(
            "/budgets",
            "give either evaluations (one budget) or budgets (several), not both",
        )),
        (StudyBudgetKind::Iterations, None, None) => Ok(StudyBudget::Iterations),
        (StudyBudgetKind::Iterations, ..) => Err(ApiError::invalid(
            "/budget",
            "an iteration budget takes no evaluations or budgets; leave budget out (equal \
             evaluations) to give them",
        )),
        (StudyBudgetKind::Evaluations, e, None) => Ok(StudyBudget::Evaluations {
            budgets: e.into_iter().collect(),
            field: "/evaluations",
        }),
        (StudyBudgetKind::Evaluations, None, Some(list)) if list.is_empty() => Err(
            ApiError::invalid("/budgets", "must list at least one budget"),
        ),
        (StudyBudgetKind::Evaluations, None, Some(list)) => Ok(StudyBudget::Evaluations {
            budgets: list,
            field: "/budgets",
        }),
    }
}

/// List studies, newest first.
///
/// The caller's own studies (every study for an admin key, or on a server
/// without keys), without their tables; `next_cursor` fetches the next
/// page.
#[utoipa::path(
    get, path = "/v1/studies", tag = "studies", params(ListQuery),
    responses(
        (status = 200, description = "A page of studies (without their tables)", body = Page<StudyView>),
        (status = 400, description = "Bad query", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_studies(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> ApiResult<Json<Page<StudyView>>> {
    let (limit, cursor) = input::page(q.limit, q.cursor.as_deref())?;
    let status = q.status;
    let page = state
        .blocking(move |state| state.service.list_studies(&caller, status, cursor, limit))
        .await?;
    Ok(Json(page.map(StudyView::from)))
}

/// A study: status, progress (finished runs) and, when done, the table.
///
/// The table compares the algorithms over their runs (best, mean, std,
/// median, worst, feasible runs, evaluations, time, mean convergence) with
/// rank-sum tests against the reference algorithm.
#[utoipa::path(
    get, path = "/v1/studies/{id}", tag = "studies",
    params(("id" = String, Path, description = "Study id", example = "study-0193d5e2-6a10-7b2c-8e4f-5c7d9a1b3e62")),
    responses(
        (status = 200, description = "The study", body = StudyView),
        (status = 404, description = "No such study: never submitted, or finished longer ago than the retention (`--retention-seconds`, `--retained-jobs`) and removed", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_study(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<StudyId>,
) -> ApiResult<Json<StudyView>> {
    let study = state
        .blocking(move |state| state.service.study(&caller, id))
        .await?;
    Ok(Json(StudyView::from(study)))
}

/// Cancel a study.
///
/// A queued study is cancelled at once; a running one stops once each of
/// its runs has finished its current iteration, and ends `cancelled`
/// without a table (the table compares complete runs only).
#[utoipa::path(
    delete, path = "/v1/studies/{id}", tag = "studies",
    params(("id" = String, Path, description = "Study id", example = "study-0193d5e2-6a10-7b2c-8e4f-5c7d9a1b3e62")),
    responses(
        (status = 202, description = "Cancellation requested (or done, for a queued study)", body = StudyView),
        (status = 404, description = "No such study (never submitted, or removed after the retention)", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The study has already finished", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel_study(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<StudyId>,
) -> ApiResult<(StatusCode, Json<StudyView>)> {
    let study = state
        .blocking(move |state| state.service.cancel_study(&caller, id))
        .await?;
    tracing::info!(study = %study.id, "study cancellation requested");
    Ok((StatusCode::ACCEPTED, Json(StudyView::from(study))))
}
