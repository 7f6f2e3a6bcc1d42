//! The HTTP API: axum routes, request/response types, RFC 9457 errors and
//! the OpenAPI document. Handlers validate and read; the [`JobService`]
//! queues work on the solver pool.

mod application;
mod auth;
mod body_limit;
mod cors;
mod error;
mod evaluations;
mod event_stream;
mod examples;
mod extract;
mod healthcheck;
mod input;
mod job_events;
mod jobs;
mod metrics;
mod ops;
mod pictures;
mod server;
mod startup;
mod studies;
mod study_events;
mod terrains;
mod types;
mod ui;

pub use application::Application;
pub use auth::key_id;
pub use healthcheck::{run as run_healthcheck, HealthcheckArgs};
pub use startup::{init_tracing, shutdown_signal};
pub use types::MAX_ITERATIONS;

use crate::jobs::JobService;
use axum::Router;
use std::sync::Arc;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// What every handler sees.
#[derive(Clone)]
pub struct AppState {
    pub service: Arc<JobService>,
    pub metrics: Arc<crate::metrics::Metrics>,
    /// Which `callback_url`s submissions may name.
    pub callbacks: Arc<crate::webhooks::CallbackPolicy>,
    /// DEM uploads read and decoded at once (`max_concurrent_uploads`),
    /// each up to its body, raster and grids: what bounds their memory.
    pub uploads: Arc<tokio::sync::Semaphore>,
}

impl AppState {
    /// Runs `work` on tokio's blocking threads and waits for it: every
    /// handler step that reads or writes the store (SQLite's fsync'd
    /// commits, a database round trip, decoding a terrain) goes through
    /// here, so no store call holds an async worker.
    pub async fn blocking<R, E>(
        &self,
        work: impl FnOnce(&AppState) -> Result<R, E> + Send + 'static,
    ) -> error::ApiResult<R>
    where
        R: Send + 'static,
        E: Into<error::ApiError> + Send + 'static,
    {
        let state = self.clone();
        tokio::task::spawn_blocking(move || work(&state).map_err(Into::into))
            .await
            .map_err(|e| {
                // A panic's message is for the log, not for the client.
                tracing::error!(error = %e, "a request's blocking work panicked");
                error::ApiError::internal("the request could not be handled")
            })?
    }

    /// The state of a service without webhooks, with fresh metrics.
    pub fn new(service: Arc<JobService>) -> AppState {
        AppState {
            metrics: Arc::default(),
            callbacks: Arc::default(),
            uploads: Arc::new(tokio::sync::Semaphore::new(
                service.limits().max_concurrent_uploads.max(1),
            )),
            service,
        }
    }
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "Ridgeline",
        description = "Plans safe, short, smooth 3-D UAV paths over real terrain \
                       (NQSMA and baselines). Every error is RFC 9457 \
                       `application/problem+json`.",
        license(name = "MIT", identifier = "MIT"),
    ),
    // Relative: the host and port that served the document (a server
    // listens where `--bind` says; 127.0.0.1:8080 by default).
    servers((url = "/", description = "The server that serves this document")),
    components(schemas(error::Problem, crate::export::ExportFormat, types::JobInclude, types::StudyProgressEvent)),
    tags(
        (name = "jobs", description = "Planning jobs on the solver pool"),
        (name = "terrains", description = "Digital elevation models"),
        (name = "studies", description = "Algorithm comparisons"),
        (name = "evaluations", description = "Scoring given paths"),
        (name = "pictures", description = "SVG pictures of jobs, studies and terrains"),
        (name = "catalogue", description = "Algorithms and scenario presets"),
        (name = "operations", description = "Health and metrics"),
    )
)]
struct ApiDoc;

/// The routes with their OpenAPI description.
fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(jobs::create_job, jobs::list_jobs))
        .routes(routes!(jobs::get_job, jobs::cancel_job))
        .routes(routes!(jobs::job_path))
        .routes(routes!(jobs::job_convergence))
        .routes(routes!(job_events::job_events))
        .routes(terrains::upload_layers(routes!(
            terrains::create_terrain,
            terrains::list_terrains
        )))
        .routes(routes!(terrains::get_terrain, terrains::delete_terrain))
        .routes(routes!(terrains::elevation))
        .routes(routes!(studies::create_study, studies::list_studies))
        .routes(routes!(studies::get_study, studies::cancel_study))
        .routes(routes!(study_events::study_events))
        .routes(routes!(evaluations::evaluate))
        .routes(routes!(pictures::job_map))
        .routes(routes!(pictures::job_profile))
        .routes(routes!(pictures::job_convergence_svg))
        .routes(routes!(pictures::study_convergence_svg))
        .routes(routes!(pictures::terrain_preview))
        .routes(routes!(ops::algorithms))
        .routes(routes!(ops::scenarios))
        .routes(routes!(ops::livez))
        .routes(routes!(ops::readyz))
        .routes(routes!(metrics::metrics))
        .routes(routes!(ui::index))
}

/// The serde-tagged `oneOf` components, their tag and the suffix of their
/// variants' names (see [`name_variants`](crate::optim::tagged_schema::name_variants)).
const TAGGED: [(&str, &str, &str); 3] = [
    ("AlgorithmSpec", "name", "Algorithm"),
    ("ObjectiveSpec", "profile", "Objective"),
    ("Obstacle", "type", "Obstacle"),
];

/// The generated description completed: security, named variants of the
/// tagged enums, examples and common headers.
fn document(mut api: utoipa::openapi::OpenApi) -> serde_json::Value {
    auth::document(&mut api);
    for (schema, tag, suffix) in TAGGED {
        crate::optim::tagged_schema::name_variants(&mut api, schema, tag, suffix);
    }
    examples::document(api)
}

/// The OpenAPI document (what `GET /openapi.json` serves).
pub fn openapi() -> serde_json::Value {
    document(api_router().split_for_parts().1)
}

/// `ridgeline openapi`: the document as pretty JSON.
pub fn openapi_json() -> String {
    serde_json::to_string_pretty(&openapi()).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// Every route, `/docs` and `/openapi.json`, without middleware (see
/// [`startup::app`]).
pub fn routes(state: AppState) -> Router {
    let (router, api) = api_router().split_for_parts();
    let api = document(api);
    router
        .route("/ui/", axum::routing::get(ui::index))
        .route("/ui/app.css", axum::routing::get(ui::stylesheet))
        .route("/ui/app.js", axum::routing::get(ui::script))
        .merge(
            utoipa_swagger_ui::SwaggerUi::new("/docs").external_url_unchecked("/openapi.json", api),
        )
        .fallback(ops::not_found)
        .method_not_allowed_fallback(ops::method_not_allowed)
        .with_state(state)
}
