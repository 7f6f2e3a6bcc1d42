//! Turning request bodies into domain objects, through the domain's own
//! validation, with JSON pointers relative to the request root.

use super::error::{ApiError, ApiResult};
use super::extract::from_value;
use super::AppState;
use crate::geo;
use crate::jobs::{Caller, LoadedTerrain, NewRun, ServiceError, TerrainId};
use crate::optim::{AlgorithmSpec, OptimError};
use crate::planning::{
    preset, Scenario, ScenarioSpec, ValidationErrors, DEFAULT_ITERATIONS, DEFAULT_POPULATION,
    PRESET_NAMES,
};
use serde_json::Value;
use std::sync::Arc;

/// Longest accepted label or terrain name.
pub const MAX_LABEL_CHARS: usize = 200;
/// Page size bounds.
pub const DEFAULT_PAGE: usize = 20;
pub const MAX_PAGE: usize = 100;

/// A validated scenario, with its default budget.
pub struct Resolved {
    pub name: String,
    /// The scenario's terrain, parsed.
    pub terrain: TerrainId,
    pub scenario: Arc<Scenario>,
    pub population: usize,
    pub iterations: usize,
}

/// `"paper-s1"` or a scenario object (pointer `/scenario`).
pub fn scenario(state: &AppState, caller: &Caller, value: Value) -> ApiResult<Resolved> {
    let (name, spec, population, iterations) = match value {
        Value::String(name) => {
            let p = preset(&name).ok_or_else(|| {
                ApiError::invalid(
                    "/scenario",
                    format!(
                        "unknown scenario preset {name:?}; presets are {}",
                        PRESET_NAMES.join(", ")
                    ),
                )
            })?;
            (p.name.to_string(), p.scenario, p.population, p.iterations)
        }
        value @ Value::Object(_) => {
            let value = localize(state, caller, value)?;
            let spec: ScenarioSpec = from_value(value, "/scenario")?;
            (
                "custom".to_string(),
                spec,
                DEFAULT_POPULATION,
                DEFAULT_ITERATIONS,
            )
        }
        _ => {
            return Err(ApiError::invalid(
                "/scenario",
                "must be a preset name or a scenario object",
            ))
        }
    };
    let (terrain, loaded) = known_terrain(state, caller, &spec.terrain)?;
    let scenario = Scenario::new(spec, loaded.grid)
        .map_err(|errors| ApiError::validation(errors).under("/scenario"))?;
    Ok(Resolved {
        name,
        terrain,
        scenario: Arc::new(scenario),
        population,
        iterations,
    })
}

/// Plan validations that may search a grid at the same time.
static PLAN_VALIDATIONS: std::sync::LazyLock<Arc<tokio::sync::Semaphore>> =
    std::sync::LazyLock::new(|| Arc::new(tokio::sync::Semaphore::new(4)));

/// [`scenario`] for a plan (a job or a study), which must also be possible
/// on its face: a goal no route can reach inside the band and around the
/// no-fly zones is a 422 here, not a job that runs and fails. Runs off the
/// async runtime: it reads the terrain and searches its grid.
///
/// A submission that would be refused (draining, a full queue) is refused
/// before the work, unless it carries an `Idempotency-Key` (`keyed`): a
/// repeated one is answered with what it made whatever the queue. At most
/// four validations search a grid at once (each is bounded, ≤ MAX_NODES
/// cells); the rest wait their turn, and a permit lasts as long as its
/// search, even when the client has gone.
pub async fn plan_scenario(
    state: &AppState,
    caller: &Caller,
    value: Value,
    keyed: bool,
) -> ApiResult<Resolved> {
    if !keyed {
        state.service.check_accepting(caller)?;
    }
    let permit = Arc::clone(&PLAN_VALIDATIONS)
        .acquire_owned()
        .await
        .map_err(|e| ApiError::internal(format!("scenario validation stopped: {e}")))?;
    let state = state.clone();
    let caller = caller.clone();
    let resolved = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let resolved = scenario(&state, &caller, value)?;
        if !crate::planning::reachable(&resolved.scenario) {
            return Err(ApiError::invalid(
                "/scenario/goal",
                crate::planning::UNREACHABLE,
            ));
        }
        Ok(resolved)
    })
    .await
    .map_err(|e| ApiError::internal(format!("scenario validation stopped: {e}")))??;
    Ok(resolved)
}

/// A scenario object with `coordinates: "wgs84"` or `point_altitudes`
/// rewritten in local metres with absolute altitudes (see
/// [`crate::geo::localize`]); any other object is returned as it is.
fn localize(state: &AppState, caller: &Caller, mut value: Value) -> ApiResult<Value> {
    if !geo::wants_localizing(&value) {
        return Ok(value);
    }
    let id = value
        .get("terrain")
        .and_then(Value::as_str)
        .unwrap_or_default()
        .to_string();
    let (_, loaded) = known_terrain(state, caller, &id)?;
    let frame = loaded.record.geo.as_ref();
    geo::localize(&mut value, &loaded.grid, frame).map_err(|errs| {
        let mut errors = ValidationErrors::default();
        for (pointer, message) in errs {
            errors.push(format!("/scenario{pointer}"), message);
        }
        ApiError::validation(errors)
    })?;
    Ok(value)
}

/// The terrain a scenario names: 422 at `/scenario/terrain` unless `id` is
/// the id of a registered terrain `caller` may see, spelt exactly
/// (an upper-cased id is not the id).
fn known_terrain(
    state: &AppState,
    caller: &Caller,
    id: &str,
) -> ApiResult<(TerrainId, LoadedTerrain)> {
    let unknown = || {
        ApiError::invalid(
            "/scenario/terrain",
            format!("no terrain with id {id:?} (see GET /v1/terrains)"),
        )
    };
    let parsed: TerrainId = id.parse().map_err(|_| unknown())?;
    match state.service.terrains().load(caller, &parsed) {
        Ok(record) => Ok((parsed, record)),
        Err(ServiceError::NotFound { .. }) => Err(unknown()),
        Err(e) => Err(e.into()),
    }
}

/// The common part of a submission: the scenario with the request's
/// budget (preset defaults where absent), seed (default 1) and label.
pub fn new_run(
    resolved: Resolved,
    population: Option<usize>,
    iterations: Option<usize>,
    seed: Option<u64>,
    label: Option<String>,
) -> ApiResult<NewRun> {
    Ok(NewRun {
        label: self::label(label, "/label")?,
        scenario_name: resolved.name,
        terrain: resolved.terrain,
        population: population.unwrap_or(resolved.population),
        iterations: iterations.unwrap_or(resolved.iterations),
        scenario: resolved.scenario,
        seed: seed.unwrap_or(1),
        callback_url: None,
        initialization: Default::default(),
        polish: false,
        owner: None,
    })
}

/// An optional `callback_url`, checked against the server's webhook
/// allow-list (422 naming `/callback_url` when refused).
pub fn callback_url(state: &AppState, url: Option<String>) -> ApiResult<Option<String>> {
    match url {
        None => Ok(None),
        Some(url) => state
            .callbacks
            .check(&url)
            .map(|u| Some(u.to_string()))
            .map_err(|message| ApiError::invalid("/callback_url", message)),
    }
}

/// An algorithm name or object at `pointer`, validated.
pub fn algorithm(value: Option<Value>, pointer: &str) -> ApiResult<AlgorithmSpec> {
    let spec = match value {
        None | Some(Value::Null) => AlgorithmSpec::default(),
        Some(Value::String(name)) => AlgorithmSpec::from_name(&name).ok_or_else(|| {
            ApiError::invalid(
                pointer,
                format!(
                    "unknown algorithm {name:?}; algorithms are {}",
                    AlgorithmSpec::NAMES.join(", ")
                ),
            )
        })?,
        Some(value) => from_value(value, pointer)?,
    };
    spec.validate().map_err(|e| match e {
        // `nqsma.alpha` → `/algorithm/alpha`
        OptimError::InvalidParameter { field, message } => {
            let param = field.rsplit('.').next().unwrap_or(&field);
            ApiError::invalid(format!("{pointer}/{param}"), message)
        }
        other => ApiError::invalid(pointer, other.to_string()),
    })?;
    Ok(spec)
}

/// An optional label of at most [`MAX_LABEL_CHARS`].
pub fn label(label: Option<String>, pointer: &str) -> ApiResult<Option<String>> {
    match label {
        Some(l) if l.chars().count() > MAX_LABEL_CHARS => Err(ApiError::invalid(
            pointer,
            format!("must be at most {MAX_LABEL_CHARS} characters"),
        )),
        other => Ok(other),
    }
}

/// Page size and cursor from a query.
pub fn page(limit: Option<usize>, cursor: Option<&str>) -> ApiResult<(usize, Option<u64>)> {
    let limit = limit.unwrap_or(DEFAULT_PAGE);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(ApiError::bad_request(format!(
            "limit must be between 1 and {MAX_PAGE}, got {limit}"
        )));
    }
    // Exactly the documented pattern: `u64::from_str` alone would also
    // take "+5".
    let cursor = match cursor {
        None => None,
        Some(c) => Some(
            Some(c)
                .filter(|c| (1..=19).contains(&c.len()) && c.bytes().all(|b| b.is_ascii_digit()))
                .and_then(|c| c.parse::<u64>().ok())
                .ok_or_else(|| {
                    ApiError::bad_request(format!(
                        "cursor {c:?} is not one this service gave out (use next_cursor)"
                    ))
                })?,
        ),
    };
    Ok((limit, cursor))
}
