use crate::planning::{AltitudeReading, PenaltyReading, SmoothnessUnit};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Ridgeline: safe, short, smooth 3-D UAV paths over real terrain.
#[derive(Debug, Parser)]
#[command(name = "ridgeline", version, about)]
pub struct Cli {
    /// Solver threads (rayon pool); default: one per core.
    #[arg(long, global = true, env = "RIDGELINE_THREADS")]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan one path and print it with its cost breakdown and metrics.
    Plan(PlanArgs),
    /// Run algorithms × seeded runs on one scenario and print the comparison table.
    Study(StudyArgs),
    /// Score a given path (start, waypoints, goal) without optimizing.
    Evaluate(EvaluateArgs),
    /// List the scenario presets with their full definitions (JSON).
    Scenarios,
    /// List the algorithms with their parameters and defaults (JSON).
    Algorithms,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Format {
    #[default]
    Text,
    Json,
    /// `plan` only: RFC 7946 GeoJSON (needs a geo-referenced terrain).
    Geojson,
    /// `plan` only: QGroundControl .plan (needs a geo-referenced terrain).
    Qgc,
    /// `plan` only: KML, altitudeMode absolute (needs a geo-referenced terrain).
    Kml,
    /// `plan` only: CSV with local x, y, z and lon, lat, alt when known.
    Csv,
}

/// Where the scenario comes from, and its budget.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// A preset: paper-s1, paper-s2, spso-christmas, or a case of the
    /// real-terrain suite (real-jacksboro-agl, …; `ridgeline scenarios`).
    #[arg(long, conflicts_with = "scenario_file")]
    pub scenario: Option<String>,
    /// A scenario as JSON, in the shape the HTTP API accepts (including
    /// `"coordinates": "wgs84"` and `"point_altitudes": "agl"`). Its
    /// `terrain` is `builtin:NAME` or the path of a DEM file.
    #[arg(long)]
    pub scenario_file: Option<PathBuf>,
    /// A DEM file (GeoTIFF .tif, SRTM .hgt, ESRI ASCII .asc with its .prj)
    /// to fly over instead of the scenario file's `terrain`.
    #[arg(long, requires = "scenario_file")]
    pub terrain_file: Option<PathBuf>,
    /// EPSG code of the DEM's CRS, for grids whose files name none (or to
    /// override the file's).
    #[arg(long)]
    pub epsg: Option<u32>,
    /// Population size (default: the preset's, or 50).
    #[arg(long)]
    pub population: Option<usize>,
    /// Iterations (default: the preset's, or 200).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Stop a run once it has used this many objective evaluations.
    #[arg(long)]
    pub max_evaluations: Option<u64>,
    /// Equal-evaluation budget: every algorithm runs until it has used this
    /// many evaluations (iterations unbounded; schedules end with the budget).
    #[arg(long, conflicts_with_all = ["iterations", "max_evaluations"])]
    pub evaluations: Option<u64>,
    /// Initial population: `guided` (a fifth seeded from the guided
    /// planner's path) or `random` (the algorithm's own initialiser, as in
    /// the paper).
    #[arg(long, value_enum, default_value_t = InitializationArg::Guided)]
    pub initialization: InitializationArg,
    /// Share of each initial population the guided path seeds, in (0, 1]
    /// (default 0.2; for experiments: see docs/science.md, "Feasible plans on real terrain").
    #[arg(long, default_value_t = crate::planning::GUIDED_SHARE)]
    pub guided_share: f64,
    /// Override the scenario's constraint handling: `feasibility-rules`
    /// (Deb's) or `static-penalty` (the paper's λ·(1 + v)).
    #[arg(long, value_enum)]
    pub constraint_handling: Option<ConstraintHandlingArg>,
    /// Override the paper profile's H: `rms` (of the altitude changes
    /// between successive points) or `std` (of the points' altitudes).
    #[arg(long, value_name = "rms|std", value_parser = reading::<AltitudeReading>)]
    pub altitude_reading: Option<AltitudeReading>,
    /// Override the unit of the paper profile's S: `radians` or `degrees`.
    #[arg(long, value_name = "radians|degrees", value_parser = reading::<SmoothnessUnit>)]
    pub smoothness_unit: Option<SmoothnessUnit>,
    /// Override how the paper profile measures terrain clearance, obstacles
    /// and altitude limits: `integrated` along the segments, `linear`
    /// (summed at points along them) or `point_wise` (at the path's points).
    #[arg(
        long,
        value_name = "integrated|linear|point_wise",
        value_parser = reading::<PenaltyReading>
    )]
    pub penalty_reading: Option<PenaltyReading>,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// A reading's option by its JSON name (`point_wise`).
fn reading<T: serde::de::DeserializeOwned>(name: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(name.to_string())).map_err(|e| e.to_string())
}

/// `--constraint-handling`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ConstraintHandlingArg {
    FeasibilityRules,
    StaticPenalty,
}

impl From<ConstraintHandlingArg> for crate::planning::ConstraintHandling {
    fn from(arg: ConstraintHandlingArg) -> Self {
        match arg {
            ConstraintHandlingArg::FeasibilityRules => Self::FeasibilityRules,
            ConstraintHandlingArg::StaticPenalty => Self::StaticPenalty,
        }
    }
}

/// `study --budget`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum BudgetArg {
    #[default]
    Evaluations,
    Iterations,
}

/// `--initialization`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum InitializationArg {
    #[default]
    Guided,
    Random,
}

impl From<InitializationArg> for crate::planning::Initialization {
    fn from(arg: InitializationArg) -> Self {
        match arg {
            InitializationArg::Guided => Self::Guided,
            InitializationArg::Random => Self::Random,
        }
    }
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// nqsma, mtbo, dbo, gwo, woa, spso, cmaes or lshade.
    #[arg(long, default_value = "nqsma")]
    pub algorithm: String,
    /// Algorithm parameters as a JSON object, e.g. '{"alpha": 0.6}'.
    #[arg(long)]
    pub params: Option<String>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave the optimizer's path as it is (no polishing pass).
    #[arg(long)]
    pub no_polish: bool,
    /// Also write map.svg, profile.svg and convergence.svg into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct StudyArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Comma-separated algorithms to compare; `name+key=value+…` sets
    /// parameters, e.g. `nqsma,nqsma+sine_cosine=false` for an ablation.
    #[arg(long, value_delimiter = ',', default_value = "nqsma,mtbo,dbo,gwo,woa")]
    pub algorithms: Vec<String>,
    /// Seeded runs per algorithm.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Test every algorithm against this one (rank-sum p-values); default: the first.
    #[arg(long)]
    pub reference: Option<String>,
    /// Leave wall times out of the output, so that two runs print identical bytes.
    #[arg(long)]
    pub no_timings: bool,
    /// Polish every run's path (off by default: a study compares algorithms).
    #[arg(long)]
    pub polish: bool,
    /// The frames the runs plan in: `all` (the eight symmetries of the
    /// map's rectangle) or comma-separated names (identity, rot90, rot180,
    /// rot270, mirror_x, mirror_y, transpose, antitranspose). Run r of every
    /// algorithm plans the scenario's image under the (r mod count)-th, so
    /// `--runs` stays the count per algorithm.
    #[arg(long, default_value = "identity", value_name = "all|NAME,NAME")]
    pub symmetries: String,
    /// How runs are bounded: `evaluations` (every algorithm gets the same
    /// evaluations: --evaluations, or population × (iterations + 1)) or
    /// `iterations` (the paper's: every algorithm makes --iterations
    /// iterations, whatever they cost).
    #[arg(long, value_enum, default_value_t = BudgetArg::Evaluations)]
    pub budget: BudgetArg,
    /// Several equal-evaluation budgets, e.g. `10000,50000`: every run is
    /// made at each, a table per budget.
    #[arg(long, value_delimiter = ',', conflicts_with = "evaluations")]
    pub budgets: Vec<u64>,
    /// Compare on this many generated instances (random start, goal and
    /// columns blocking the direct line, on the scenario's terrain)
    /// instead of the scenario: a table per instance, and each
    /// algorithm's mean rank and win rate over them.
    #[arg(long, value_name = "N")]
    pub instances: Option<usize>,
    /// Seed of the generated instances.
    #[arg(long, default_value_t = 1)]
    pub instance_seed: u64,
    /// Also write study-convergence.svg (mean curves) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Run the study on every case of a suite instead of one scenario:
    /// `real-terrain` (the real DEMs of the data directory).
    #[arg(long, conflicts_with_all = ["scenario", "scenario_file"])]
    pub suite: Option<String>,
}

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// JSON file: `[[x, y, z], ...]` or `{"path": [[x, y, z], ...]}` (a plan's JSON output works).
    #[arg(long)]
    pub path: PathBuf,
}
