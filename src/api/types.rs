//! Request and response bodies of the HTTP API.

use crate::jobs::{JobStatus, PoolStats};
use crate::optim::{AlgorithmSpec, ConvergencePoint, StopReason};
use crate::planning::{Initialization, InstancesSpec, ScenarioSpec, Symmetry};
use crate::terrain::{DemFormat, HillsSpec};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

/// `POST /v1/jobs`: what to plan and how.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "scenario": "paper-s1",
    "algorithm": {"name": "nqsma"},
    "population": 50,
    "iterations": 200,
    "seed": 1,
    "label": "survey leg 3"
}))]
pub struct JobRequest {
    /// A preset name (`GET /v1/scenarios`) or a full scenario whose
    /// `terrain` is a terrain id (`builtin:paper` or one from `POST /v1/terrains`).
    /// A scenario object may add `"coordinates": "wgs84"` (on a
    /// geo-referenced terrain: `start`/`goal` as `[lon, lat, alt]`,
    /// obstacle `center`s as `[lon, lat]` or `[lon, lat, alt]`, degrees) and
    /// `"point_altitudes": "agl"` (altitudes above the ground instead of
    /// above mean sea level, the default `"amsl"`).
    #[schema(value_type = ScenarioInput)]
    pub scenario: serde_json::Value,
    /// The optimizer and its parameters (default: NQSMA with the paper's
    /// parameters); a bare name such as `"gwo"` also works.
    #[serde(default)]
    #[schema(value_type = Option<AlgorithmInput>)]
    pub algorithm: Option<serde_json::Value>,
    /// Population size (default: the preset's, or 50).
    #[schema(schema_with = population_schema)]
    pub population: Option<usize>,
    /// Iterations (default: the preset's, or 200).
    #[serde(default, deserialize_with = "bounded_iterations")]
    #[schema(schema_with = iterations_schema)]
    pub iterations: Option<usize>,
    /// RNG seed (default 1); the same request and seed give the same path.
    pub seed: Option<u64>,
    /// Initial population: `guided` (default: a fifth seeded from the
    /// guided planner's path, the rest from the algorithm's own
    /// initialiser) or `random` (the algorithm's own only, as in the paper).
    pub initialization: Option<Initialization>,
    /// Polish the optimizer's path (default true): shortcuts, redundant
    /// waypoints and corners, never raising the cost or losing feasibility.
    pub polish: Option<bool>,
    /// Free text to recognise the job by (at most 200 characters).
    pub label: Option<String>,
    /// Webhook: the final job is POSTed here when it ends (succeeded,
    /// failed or cancelled), signed with `Ridgeline-Signature`. An absolute
    /// http(s) URL (at most 2048 characters) whose host is on the server's
    /// allow-list (`webhook_allowed_hosts`).
    #[schema(example = "https://hooks.example.com/ridgeline")]
    pub callback_url: Option<String>,
}

/// Most iterations of a job or study run, whatever `max_evaluations`
/// would allow: a bound of its own, so the schema can state one.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// The smallest population any algorithm accepts (NQSMA, MTBO, WOA,
/// SPSO; others need 3 or 4, a 422 the schema cannot express).
pub const MIN_POPULATION: usize = 2;

/// `population`: [`MIN_POPULATION`] to [`Budget::MAX_POPULATION`](crate::optim::Budget::MAX_POPULATION).
pub fn population_schema() -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{ObjectBuilder, SchemaType, Type};
    ObjectBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Integer, Type::Null]))
        .minimum(Some(MIN_POPULATION))
        .maximum(Some(crate::optim::Budget::MAX_POPULATION))
        .description(Some(
            "Population size (default: the preset's, or 50); at least the algorithm's minimum \
             (2; DBO, CMA-ES and L-SHADE 4, GWO 3), and population × (iterations + 1) within \
             the server's max_evaluations.",
        ))
        .examples([serde_json::json!(50)])
        .build()
}

/// `iterations`: 1 to [`MAX_ITERATIONS`].
pub fn iterations_schema() -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{ObjectBuilder, SchemaType, Type};
    ObjectBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Integer, Type::Null]))
        .minimum(Some(1))
        .maximum(Some(MAX_ITERATIONS))
        .description(Some(
            "Iterations (default: the preset's, or 200); population × (iterations + 1) within \
             the server's max_evaluations.",
        ))
        .examples([serde_json::json!(200)])
        .build()
}

/// `"all"` or a non-empty list of symmetry names (a 422 at `/symmetries`,
/// or at the unknown name's `/symmetries/i`).
fn symmetry_list<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<Vec<Symmetry>>, D::Error> {
    use serde::de::{Error, SeqAccess, Visitor};
    struct List;
    impl<'de> Visitor<'de> for List {
        type Value = Option<Vec<Symmetry>>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("\"all\" or a list of symmetry names")
        }
        fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_str<E: Error>(self, s: &str) -> Result<Self::Value, E> {
            match s {
                "all" => Ok(Some(Symmetry::ALL.to_vec())),
                other => Err(E::custom(format!(
                    "must be \"all\" or a list of symmetry names, got {other:?}"
                ))),
            }
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut list = Vec::new();
            while let Some(s) = seq.next_element::<Symmetry>()? {
                list.push(s);
            }
            if list.is_empty() {
                return Err(A::Error::custom(
                    "must name at least one symmetry, or be \"all\"",
                ));
            }
            Ok(Some(list))
        }
    }
    d.deserialize_any(List)
}

fn symmetries_schema() -> utoipa::openapi::schema::Schema {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema, Type};
    let names: Vec<&str> = Symmetry::ALL.iter().map(|s| s.name()).collect();
    let string = |values: Vec<&str>| {
        ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(values))
    };
    let one_of = OneOfBuilder::new()
        .item(string(vec!["all"]))
        .item(ArrayBuilder::new().items(string(names)).min_items(Some(1)))
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .description(Some(
            "The frames the runs plan in (default [\"identity\"]): `\"all\"` (the eight \
             symmetries of the map's rectangle) or a list. Run r of every algorithm plans the \
             image of the scenario under `symmetries[r % len]`, so `runs` stays the count per \
             algorithm; the table's costs are frame-independent, and a run's path is in its \
             own frame.",
        ))
        .examples([
            serde_json::json!("all"),
            serde_json::json!(["identity", "mirror_x"]),
        ])
        .build();
    Schema::OneOf(one_of)
}

/// Refuses `iterations` over [`MAX_ITERATIONS`] while parsing (a 422 at `/iterations`).
fn bounded_iterations<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    match Option::<usize>::deserialize(d)? {
        Some(n) if n > MAX_ITERATIONS => Err(serde::de::Error::custom(format!(
            "must be at most {MAX_ITERATIONS}, got {n}"
        ))),
        n => Ok(n),
    }
}

/// `[[x, y, z], …]` from start to goal, 2 to 66 points: the schema of a
/// `Vec<[f64; 3]>`, whose inner length the derived schema leaves out.
pub fn point_list_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, KnownFormat, ObjectBuilder, SchemaFormat, Type};
    let coordinate = ObjectBuilder::new()
        .schema_type(Type::Number)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)));
    let point = ArrayBuilder::new()
        .items(coordinate)
        .min_items(Some(3))
        .max_items(Some(3));
    ArrayBuilder::new()
        .items(point)
        .min_items(Some(2))
        .max_items(Some(crate::planning::MAX_WAYPOINTS + 2))
        .description(Some(
            "Start, waypoints and goal as [x, y, z]; the ends must be the scenario's \
             start and goal, the waypoint count is free (0–64).",
        ))
        .build()
}

/// A preset name or an inline scenario.
#[allow(dead_code)]
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum ScenarioInput {
    /// A preset, e.g. `paper-s1`.
    Preset(String),
    /// A full scenario definition.
    Scenario(Box<ScenarioSpec>),
}

/// An algorithm name with default parameters, or an algorithm with parameters.
#[allow(dead_code)]
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum AlgorithmInput {
    /// `nqsma`, `mtbo`, `dbo`, `gwo`, `woa`, `spso`, `cmaes` or `lshade`.
    Name(String),
    Algorithm(AlgorithmSpec),
}

/// `POST /v1/studies`: algorithms × seeded runs on one scenario.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "scenario": "paper-s1",
    "algorithms": ["nqsma", "gwo"],
    "runs": 5,
    "population": 30,
    "iterations": 50,
    "seed": 1
}))]
pub struct StudyRequest {
    #[schema(value_type = ScenarioInput)]
    pub scenario: serde_json::Value,
    /// Algorithms to compare (default: the paper's five with their defaults).
    #[serde(default)]
    #[schema(value_type = Option<Vec<AlgorithmInput>>)]
    pub algorithms: Option<Vec<serde_json::Value>>,
    /// Seeded runs per algorithm (default 10).
    #[schema(minimum = 1, example = 10)]
    pub runs: Option<usize>,
    #[schema(schema_with = population_schema)]
    pub population: Option<usize>,
    #[serde(default, deserialize_with = "bounded_iterations")]
    #[schema(schema_with = iterations_schema)]
    pub iterations: Option<usize>,
    /// Study seed; run r of every algorithm uses the same derived seed (default 1).
    pub seed: Option<u64>,
    /// Initial populations: `guided` (default) or `random` (the paper's).
    pub initialization: Option<Initialization>,
    /// Polish every run's path (default false: a study compares algorithms).
    pub polish: Option<bool>,
    pub label: Option<String>,
    /// How the runs' effort is bounded: `evaluations` (default: every
    /// algorithm gets the same number of objective evaluations, which its
    /// schedules end with) or `iterations` (the paper's: every algorithm
    /// makes `iterations` iterations, whatever they cost; algorithms spend
    /// different evaluations per iteration).
    pub budget: Option<StudyBudgetKind>,
    /// The equal-evaluation budget (default: population × (iterations +
    /// 1), what the iterations nominally buy); `iterations` then only
    /// bounds it from above.
    #[schema(minimum = 1, example = 10000)]
    pub evaluations: Option<u64>,
    /// Several equal-evaluation budgets (1–4 distinct values, instead of
    /// `evaluations`): every run is made at each, and the study reports a
    /// table per budget (`tables`), the main one at the largest.
    #[schema(min_items = 1, max_items = 4, example = json!([10000, 50000]))]
    pub budgets: Option<Vec<u64>>,
    /// Compare on generated instances instead of the scenario as given:
    /// seeded random starts, goals and fields of columns that block the
    /// direct line, on the scenario's terrain with its limits, weights and
    /// objective. The study then reports a table per instance (`tables`)
    /// and each algorithm's mean rank and win rate over them (`rankings`).
    pub instances: Option<InstancesSpec>,
    /// Algorithm the others are tested against with the rank-sum test
    /// (default: the first).
    pub reference: Option<String>,
    #[serde(default, deserialize_with = "symmetry_list")]
    #[schema(schema_with = symmetries_schema)]
    pub symmetries: Option<Vec<Symmetry>>,
    /// Webhook: the final study is POSTed here when it ends (see
    /// `JobRequest.callback_url`).
    #[schema(example = "https://hooks.example.com/ridgeline")]
    pub callback_url: Option<String>,
}

/// How a study bounds its runs' effort.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum StudyBudgetKind {
    /// Equal objective evaluations for every algorithm (default).
    Evaluations,
    /// The paper's iteration budget.
    Iterations,
}

/// `POST /v1/terrains` with a JSON body: exactly one of `synthetic` and `grid`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "hills-7",
    "synthetic": {"width": 1000, "height": 1000, "cell_size": 10, "peaks": 8, "max_height": 300, "seed": 7}
}))]
pub struct TerrainRequest {
    /// Display name (default `synthetic` or `grid`).
    pub name: Option<String>,
    /// Seeded Gaussian hills.
    pub synthetic: Option<HillsSpec>,
    /// An inline grid.
    pub grid: Option<GridInput>,
}

/// A regular grid of heights, row-major, row 0 the southernmost.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridInput {
    /// Samples per row (≥ 2).
    #[schema(minimum = 2)]
    pub cols: usize,
    /// Rows (≥ 2).
    #[schema(minimum = 2)]
    pub rows: usize,
    /// Spacing of samples (m).
    #[schema(schema_with = grid_cell_size_schema)]
    pub cell_size: f64,
    /// Coordinates [x, y] of sample (0, 0) (default [0, 0]).
    #[serde(default)]
    #[schema(schema_with = grid_origin_schema)]
    pub origin: [f64; 2],
    /// `cols × rows` heights (m), row 0 first, each within −12,000 to 9,000 m
    /// (read as f64 so an out-of-range value is named, not a JSON error).
    #[schema(schema_with = grid_heights_schema)]
    pub heights: Vec<f64>,
}

// The grid's schemas state the bounds `Terrain::new` checks (terrain::bounds).
fn grid_cell_size_schema() -> utoipa::openapi::schema::Object {
    crate::terrain::bounds::number_schema(
        crate::terrain::bounds::CELL_SIZES,
        "Spacing of samples (m).",
    )
}

fn grid_origin_schema() -> utoipa::openapi::schema::Array {
    crate::terrain::bounds::origin_schema("Coordinates [x, y] of sample (0, 0) (default [0, 0]).")
}

fn grid_heights_schema() -> utoipa::openapi::schema::Array {
    crate::terrain::bounds::heights_schema(
        "`cols × rows` heights (m), row 0 first, each within −12,000 to 9,000 m.",
    )
}

/// Query of `POST /v1/terrains` with a DEM file body.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TerrainUploadQuery {
    /// Display name of an uploaded DEM file (default `upload`); for an SRTM
    /// tile also where its south-west corner is read from (`N45E006.hgt`).
    #[param(example = "N45E006.hgt")]
    pub name: Option<String>,
    /// The body's format (`asc`, `geotiff`, `hgt`), when the Content-Type
    /// does not say it (`application/octet-stream`: detected from the
    /// content when absent).
    #[param(schema_with = dem_format_schema, example = "hgt")]
    pub format: Option<DemFormat>,
    /// EPSG code of the grid's CRS (1–65535): for ASCII grids without a
    /// `.prj`, and overriding a file's own CRS.
    #[param(minimum = 1, maximum = 65535, example = 32616)]
    pub epsg: Option<u32>,
    /// The `.prj` (WKT) of an ASCII grid, URL-encoded, at most 8192
    /// characters (`curl --url-query prj@grid.prj`).
    pub prj: Option<String>,
    /// South-west corner `lon,lat` (whole degrees) of an SRTM tile, instead
    /// of its file name.
    #[param(
        pattern = r"^-?[0-9]{1,12}(\.[0-9]{1,12})?,-?[0-9]{1,12}(\.[0-9]{1,12})?$",
        example = "6,45"
    )]
    pub origin: Option<String>,
    /// Keep only this box of the DEM file: `west,south,east,north`, in WGS
    /// 84 degrees (default) or in the file's own CRS (`bbox_crs=file`). The
    /// crop keeps every sample needed inside the box, and happens before
    /// any resampling.
    #[param(
        pattern = r"^-?[0-9]{1,12}(\.[0-9]{1,12})?(,-?[0-9]{1,12}(\.[0-9]{1,12})?){3}$",
        example = "7.2,46.2,7.6,46.5"
    )]
    pub bbox: Option<String>,
    /// What `bbox` is in: `wgs84` (longitude/latitude, the default) or
    /// `file` (the DEM's own x/y).
    #[param(schema_with = bbox_crs_schema, example = "wgs84")]
    pub bbox_crs: Option<String>,
}

fn bbox_crs_schema() -> utoipa::openapi::schema::Object {
    utoipa::openapi::schema::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::String)
        .enum_values(Some(["wgs84", "file"]))
        .build()
}

/// `?format=` of a DEM upload: the names [`DemFormat`] reads, aliases too.
fn dem_format_schema() -> utoipa::openapi::schema::Object {
    utoipa::openapi::schema::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::String)
        .enum_values(Some(["asc", "geotiff", "tif", "tiff", "hgt"]))
        .build()
}

/// Cursor pagination.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PageQuery {
    /// Page size, 1–100 (default 20).
    #[param(minimum = 1, maximum = 100, example = 20)]
    pub limit: Option<usize>,
    /// `next_cursor` of the previous page (its decimal digits).
    #[param(pattern = r"^[0-9]{1,19}$", example = "42")]
    pub cursor: Option<String>,
}

/// Job and study listing filters and pagination.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only those with this status.
    #[param(example = "succeeded")]
    pub status: Option<JobStatus>,
    /// Page size, 1–100 (default 20).
    #[param(minimum = 1, maximum = 100, example = 20)]
    pub limit: Option<usize>,
    /// `next_cursor` of the previous page (its decimal digits).
    #[param(pattern = r"^[0-9]{1,19}$", example = "42")]
    pub cursor: Option<String>,
}

/// Where to sample heights: `points` or `line` (+ `samples`).
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ElevationQuery {
    /// `x,y;x,y;…` in the terrain's coordinates (decimal numbers, no
    /// spaces). Give `points` or `line`, not both.
    #[param(
        pattern = r"^-?[0-9]{1,12}(\.[0-9]{1,12})?,-?[0-9]{1,12}(\.[0-9]{1,12})?(;-?[0-9]{1,12}(\.[0-9]{1,12})?,-?[0-9]{1,12}(\.[0-9]{1,12})?)*$",
        example = "100,500;250,250"
    )]
    pub points: Option<String>,
    /// `x0,y0,x1,y1`: a straight line sampled evenly, ends included.
    #[param(
        pattern = r"^-?[0-9]{1,12}(\.[0-9]{1,12})?(,-?[0-9]{1,12}(\.[0-9]{1,12})?){3}$",
        example = "0,0,1000,1000"
    )]
    pub line: Option<String>,
    /// Samples along `line` (2 up to max_elevation_samples, by default
    /// 10 000; default 100).
    #[param(minimum = 2, maximum = 10000, example = 50)]
    pub samples: Option<usize>,
}

/// One sampled height.
#[derive(Debug, Serialize, ToSchema)]
pub struct ElevationSample {
    pub x: f64,
    pub y: f64,
    /// Bilinearly interpolated ground height (m).
    pub z: f64,
}

#[derive(Debug, Serialize, ToSchema)]
pub struct ElevationResponse {
    pub terrain: crate::jobs::TerrainId,
    pub samples: Vec<ElevationSample>,
}

/// `GET /v1/jobs/{id}/path`.
#[derive(Debug, Serialize, ToSchema)]
pub struct PathResponse {
    pub job: crate::jobs::JobId,
    pub status: JobStatus,
    pub stop_reason: StopReason,
    /// Start, waypoints and goal as [x, y, z] (m, z absolute).
    pub path: Vec<[f64; 3]>,
    /// Total cost of the path.
    pub cost: f64,
    pub feasible: bool,
    /// The same points as WGS 84 [longitude, latitude, altitude] (degrees,
    /// degrees, metres above mean sea level as the DEM gives them); present
    /// when the terrain is geo-referenced.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_wgs84: Option<Vec<[f64; 3]>>,
    /// The terrain's CRS (the frame of `path`), when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crs: Option<crate::terrain::GeoFrame>,
}

/// `GET /v1/jobs/{id}`: the job and, on a geo-referenced terrain, its
/// result's path in WGS 84.
///
/// Its OpenAPI name is `JobView`, the name clients were generated with
/// (the Rust `jobs::JobView` is the schema `Job`).
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = JobView)]
pub struct JobDetail {
    #[serde(flatten)]
    pub job: crate::jobs::JobView,
    /// The result's `path` as WGS 84 [longitude, latitude, altitude]
    /// (degrees, degrees, metres above mean sea level as the DEM gives
    /// them); present when the job has a result on a geo-referenced terrain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_wgs84: Option<Vec<[f64; 3]>>,
}

/// The kind of a job's server-sent event.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum JobEventName {
    /// `data` is the job without its result (a `Job` document).
    Status,
    /// `data` is the job's progress: iteration, evaluations, best cost.
    Progress,
}

/// One event of `GET /v1/jobs/{id}/events`, as an SSE client (or
/// schemathesis) parses it from the stream.
#[allow(dead_code)]
#[derive(Debug, Serialize, ToSchema)]
pub struct JobEvent {
    pub event: JobEventName,
    /// `{attempt}-{status}[-{iteration}]`: sent back as `Last-Event-ID`,
    /// the stream resumes after it.
    pub id: String,
    /// The event's JSON document, on one `data:` line.
    pub data: String,
}

/// The body of `GET /v1/jobs/{id}/events`: the stream is text (what the
/// document's example shows, and linters check it against); each event
/// in it parses to a `JobEvent` (what schemathesis checks every real
/// event against). OpenAPI 3.1 has no way to say "a stream of these".
#[allow(dead_code)]
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum JobEventStream {
    /// The stream as sent: `event:`, `id:` and `data:` lines, a blank line
    /// after each event.
    Text(String),
    /// One event of it, parsed.
    Event(JobEvent),
}

impl JobEventName {
    /// The `event:` line's name.
    pub fn as_str(&self) -> &'static str {
        match self {
            JobEventName::Status => "status",
            JobEventName::Progress => "progress",
        }
    }
}

/// The `event:` names of `GET /v1/studies/{id}/events`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StudyEventName {
    /// `data` is the study without its table (a `Study` document).
    Status,
    /// `data` is a `StudyProgressEvent`: runs finished, best cost per algorithm.
    Progress,
}

impl StudyEventName {
    /// The `event:` line's name.
    pub fn as_str(&self) -> &'static str {
        match self {
            StudyEventName::Status => "status",
            StudyEventName::Progress => "progress",
        }
    }
}

/// One event of `GET /v1/studies/{id}/events`, as an SSE client parses
/// it from the stream.
#[allow(dead_code)]
#[derive(Debug, Serialize, ToSchema)]
pub struct StudyEvent {
    pub event: StudyEventName,
    /// `{status}[-{completed runs}]`: sent back as `Last-Event-ID`, the
    /// stream resumes after it.
    pub id: String,
    /// The event's JSON document, on one `data:` line.
    pub data: String,
}

/// The body of `GET /v1/studies/{id}/events`: text, each event of which
/// parses to a `StudyEvent` (as for a job's stream, `JobEventStream`).
#[allow(dead_code)]
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum StudyEventStream {
    /// The stream as sent: `event:`, `id:` and `data:` lines, a blank line
    /// after each event.
    Text(String),
    /// One event of it, parsed.
    Event(StudyEvent),
}

/// A study's `progress` event: how many runs have finished, and where
/// every algorithm stands.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
pub struct StudyProgressEvent {
    pub completed_runs: usize,
    pub total_runs: usize,
    /// In the study's table order.
    pub algorithms: Vec<AlgorithmProgress>,
}

/// One algorithm of a running study.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
pub struct AlgorithmProgress {
    pub algorithm: String,
    /// Its runs that have succeeded (as the study's `progress` counts them).
    pub completed_runs: usize,
    /// Its runs in the study (every instance and budget).
    pub runs: usize,
    /// The lowest best cost any of its runs has reached so far, finished
    /// or running: the optimizer's, before polishing (`null` while none
    /// has a finite one).
    pub best_cost: Option<f64>,
}

/// What `?include=` may add to a job document (the schema of the query
/// value, which `api::jobs` reads as text).
#[allow(dead_code)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobInclude {
    /// The result's convergence curve.
    Convergence,
}

/// Query of `GET /v1/jobs/{id}`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct JobQuery {
    /// A part left out of the document by default: `convergence` adds the
    /// result's convergence curve.
    #[param(value_type = Option<JobInclude>, example = "convergence")]
    pub include: Option<String>,
}

/// Query of `GET /v1/jobs/{id}/convergence`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ConvergenceQuery {
    /// At most this many points, evenly spaced by iteration, always with the
    /// first and the last; default: every point.
    #[param(minimum = 2, maximum = 1000000, example = 200)]
    pub points: Option<usize>,
}

/// Query of `GET /v1/jobs/{id}/path`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PathQuery {
    /// `json` (default), `geojson`, `qgc` (QGroundControl .plan), `kml` or
    /// `csv`. geojson, qgc and kml need a geo-referenced terrain (409 otherwise).
    #[param(value_type = Option<crate::export::ExportFormat>, example = "qgc")]
    pub format: Option<String>,
}

/// `GET /v1/jobs/{id}/convergence`.
#[derive(Debug, Serialize, ToSchema)]
pub struct ConvergenceResponse {
    pub job: crate::jobs::JobId,
    pub status: JobStatus,
    /// Best cost after initialisation (iteration 0) and after every iteration.
    pub convergence: Vec<ConvergencePoint>,
}

/// `GET /livez`, `GET /readyz`.
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// `ok`, or `unavailable` for a failed readiness check.
    pub status: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pool: Option<PoolStats>,
}
