use super::args::{
    BudgetArg, Cli, Command, EvaluateArgs, Format, PlanArgs, ScenarioArgs, StudyArgs,
};
use super::output;
use super::plot;
use crate::export::{ExportFormat, Mission};
use crate::geo;
use crate::optim::{catalogue, AlgorithmSpec, Budget, NoObserver};
use crate::planning::budget::{self, BudgetLimits, RunShape};
use crate::planning::{
    evaluate_given_path, generate_instances, plan, preset, presets, reachable, real_terrain,
    run_study, InstancesSpec, ObjectiveSpec, PlanSettings, Planner, Scenario, ScenarioSpec,
    StudySpec, Symmetry, DEFAULT_ITERATIONS, DEFAULT_POPULATION, MAX_BUDGETS, PRESET_NAMES,
    UNREACHABLE,
};
use crate::terrain::GeoFrame;
use crate::terrain::{self, Terrain};
use std::error::Error;
use std::sync::Arc;

type CliResult<T> = Result<T, Box<dyn Error>>;

/// Runs one command, printing its result to stdout.
pub fn execute(cli: Cli) -> CliResult<()> {
    if let Some(threads) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()?;
    }
    match cli.command {
        Command::Plan(args) => plan_command(args),
        Command::Study(args) => study_command(args),
        Command::Evaluate(args) => evaluate_command(args),
        Command::Scenarios => {
            println!("{}", serde_json::to_string_pretty(&presets())?);
            Ok(())
        }
        Command::Algorithms => {
            println!("{}", serde_json::to_string_pretty(&catalogue())?);
            Ok(())
        }
    }
}

/// A loaded scenario with the budget it asks for.
struct Loaded {
    name: String,
    scenario: Arc<Scenario>,
    budget: Budget,
    terrain: Arc<Terrain>,
    /// The terrain's geo-reference (DEM files with a CRS).
    frame: Option<GeoFrame>,
}

fn load(args: &ScenarioArgs) -> CliResult<Loaded> {
    if !(args.guided_share > 0.0 && args.guided_share <= 1.0) {
        return Err(format!(
            "--guided-share must be in (0, 1], got {}",
            args.guided_share
        )
        .into());
    }
    let mut terrain = None;
    let (name, spec, population, iterations) = match (&args.scenario, &args.scenario_file) {
        (Some(name), _) => {
            let p = preset(name).ok_or_else(|| {
                format!(
                    "unknown scenario {name:?}; presets are {}",
                    PRESET_NAMES.join(", ")
                )
            })?;
            (p.name.to_string(), p.scenario, p.population, p.iterations)
        }
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let mut value: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: invalid scenario: {e}", path.display()))?;
            let terrain_id = match &args.terrain_file {
                Some(file) => file.display().to_string(),
                None => value
                    .get("terrain")
                    .and_then(serde_json::Value::as_str)
                    .unwrap_or_default()
                    .to_string(),
            };
            let (grid, frame) = resolve_terrain(&terrain_id, args.epsg)?;
            geo::localize(&mut value, &grid, frame.as_ref()).map_err(|errors| {
                let list: Vec<String> = errors.iter().map(|(p, m)| format!("{p}: {m}")).collect();
                format!("{}: {}", path.display(), list.join("; "))
            })?;
            value["terrain"] = terrain_id.into();
            let spec: ScenarioSpec = serde_json::from_value(value)
                .map_err(|e| format!("{}: invalid scenario: {e}", path.display()))?;
            terrain = Some((grid, frame));
            (
                path.display().to_string(),
                spec,
                DEFAULT_POPULATION,
                DEFAULT_ITERATIONS,
            )
        }
        (None, None) => return Err("give --scenario or --scenario-file".into()),
    };
    let (terrain, frame) = match terrain {
        Some(t) => t,
        None => resolve_terrain(&spec.terrain, args.epsg)?,
    };
    let mut spec = spec;
    if let Some(handling) = args.constraint_handling {
        spec.constraint_handling = handling.into();
    }
    override_reading(&mut spec, args)?;
    let scenario =
        Scenario::new(spec, Arc::clone(&terrain)).map_err(|e| format!("invalid scenario: {e}"))?;
    let mut budget = Budget::new(
        args.population.unwrap_or(population),
        args.iterations.unwrap_or(iterations),
    );
    if let Some(max) = args.max_evaluations {
        budget = budget.with_max_evaluations(max);
    }
    if let Some(total) = args.evaluations {
        // Every iteration uses at least one evaluation, so E iterations
        // never bind before the evaluation cap does.
        let iterations = usize::try_from(total).map_err(|_| "--evaluations is too large")?;
        budget = Budget::new(budget.population, iterations.max(1)).with_max_evaluations(total);
    }
    Ok(Loaded {
        name,
        scenario: Arc::new(scenario),
        budget,
        terrain,
        frame,
    })
}

/// The planner of a scenario to plan: one whose goal is reachable at all
/// (the check the service answers with a 422).
fn plannable(loaded: &Loaded) -> CliResult<Planner> {
    if !reachable(&loaded.scenario) {
        return Err(format!("invalid scenario: /goal {}", UNREACHABLE).into());
    }
    Ok(Planner::new(Arc::clone(&loaded.scenario))?)
}

/// The same budget check as the service's, without its limits: each
/// algorithm's minimum population, the population cap, at least one
/// iteration (errors name the flag).
fn check_budget(loaded: &Loaded, algorithms: &[AlgorithmSpec], runs: usize) -> CliResult<()> {
    let shape = RunShape {
        algorithms,
        population: loaded.budget.population,
        iterations: loaded.budget.iterations,
        dimension: loaded.scenario.largest_dimension(),
        runs,
        tables: 1,
    };
    budget::check(&shape, &BudgetLimits::NONE).map_err(|refusal| {
        let list: Vec<String> = refusal
            .errors
            .errors
            .iter()
            .map(|e| format!("--{}: {}", e.pointer.trim_start_matches('/'), e.message))
            .collect();
        list.join("; ").into()
    })
}

/// `builtin:NAME` or the path of a DEM file (GeoTIFF, SRTM .hgt, ESRI
/// ASCII grid), geo-referenced when the file (or `epsg`) gives a CRS.
fn resolve_terrain(id: &str, epsg: Option<u32>) -> CliResult<(Arc<Terrain>, Option<GeoFrame>)> {
    if let Some(name) = id.strip_prefix("builtin:") {
        return terrain::builtin(name)
            .map(|t| (Arc::new(t), None))
            .ok_or_else(|| {
                format!(
                    "unknown built-in terrain {name:?}; built-ins are {}",
                    terrain::BUILTIN_NAMES.join(", ")
                )
                .into()
            });
    }
    let loaded = geo::load_dem_file(
        std::path::Path::new(id),
        epsg,
        &terrain::ReadLimits::default(),
    )
    .map_err(|e| format!("terrain {id}: {e}"))?;
    Ok((Arc::new(loaded.terrain), loaded.frame))
}

/// `name` or `name+key=value+…` (values are JSON scalars), e.g.
/// `nqsma+sine_cosine=false`: a variant for ablation studies.
fn algorithm_variant(entry: &str) -> CliResult<AlgorithmSpec> {
    let mut parts = entry.split('+');
    let name = parts.next().unwrap_or_default().trim();
    let mut params = serde_json::Map::new();
    for part in parts {
        let (key, value) = part
            .split_once('=')
            .ok_or_else(|| format!("{entry:?}: expected key=value after '+', got {part:?}"))?;
        let value = serde_json::from_str(value.trim())
            .unwrap_or_else(|_| serde_json::Value::String(value.trim().to_string()));
        params.insert(key.trim().to_string(), value);
    }
    algorithm(name, Some(&serde_json::Value::Object(params).to_string()))
}

/// `{"name": name, ...params}` through the same deserializer the API uses.
fn algorithm(name: &str, params: Option<&str>) -> CliResult<AlgorithmSpec> {
    let mut value = match params {
        Some(text) => serde_json::from_str::<serde_json::Value>(text)
            .map_err(|e| format!("--params is not JSON: {e}"))?,
        None => serde_json::json!({}),
    };
    let object = value
        .as_object_mut()
        .ok_or("--params must be a JSON object")?;
    object.insert("name".into(), name.into());
    let spec: AlgorithmSpec = serde_json::from_value(value).map_err(|e| {
        format!(
            "algorithm {name:?}: {e} (algorithms: {})",
            AlgorithmSpec::NAMES.join(", ")
        )
    })?;
    spec.validate()?;
    Ok(spec)
}

fn plan_command(args: PlanArgs) -> CliResult<()> {
    let loaded = load(&args.scenario)?;
    let algorithm = algorithm(&args.algorithm, args.params.as_deref())?;
    check_budget(&loaded, std::slice::from_ref(&algorithm), 1)?;
    let settings = PlanSettings {
        algorithm,
        budget: loaded.budget.clone(),
        seed: args.seed,
        initialization: args.scenario.initialization.into(),
        guided_share: args.scenario.guided_share,
        polish: !args.no_polish,
    };
    let format = args.scenario.format;
    let export = match format {
        Format::Text | Format::Json => None,
        Format::Geojson => Some(ExportFormat::Geojson),
        Format::Qgc => Some(ExportFormat::Qgc),
        Format::Kml => Some(ExportFormat::Kml),
        Format::Csv => Some(ExportFormat::Csv),
    };
    if export.is_some_and(ExportFormat::needs_wgs84) && loaded.frame.is_none() {
        return Err(format!(
            "--format {} needs a geo-referenced terrain (a DEM file with a CRS, or --epsg); {} has none",
            export.map_or("", ExportFormat::extension_name),
            loaded.scenario.spec().terrain
        )
        .into());
    }
    let planner = plannable(&loaded)?;
    let result = plan(&planner, &settings, &mut NoObserver)?;
    if let Some(dir) = &args.plot {
        let scenario = planner.scenario();
        plot::announce(&plot::write_plan_pictures(
            dir,
            &loaded.name,
            scenario,
            &result,
        )?);
    }
    match export {
        None if format == Format::Json => {
            println!("{}", serde_json::to_string_pretty(&result)?)
        }
        None => print!("{}", output::plan_text(&loaded.name, &result)),
        Some(export) => {
            let mission = Mission::new(
                "plan",
                &result,
                Some(&loaded.terrain),
                loaded.frame.as_ref(),
            )?;
            let text = mission
                .render(export)
                .ok_or("the path has no WGS 84 coordinates")?;
            print!("{text}");
            if !text.ends_with('\n') {
                println!();
            }
        }
    }
    Ok(())
}

fn study_command(args: StudyArgs) -> CliResult<()> {
    if args.suite.is_some() {
        return suite_command(args);
    }
    let loaded = load(&args.scenario)?;
    let algorithms = args
        .algorithms
        .iter()
        .map(|a| algorithm_variant(a))
        .collect::<CliResult<Vec<_>>>()?;
    let spec = study_spec(&args, &loaded, algorithms)?;
    check_budget(&loaded, &spec.algorithms, spec.tasks().len())?;
    if spec.runs == 0 {
        return Err("--runs must be at least 1".into());
    }
    let mut report = run_study(&plannable(&loaded)?, &loaded.name, &spec)?;
    // Variants are reported under the label they were asked for.
    report.relabel(&labels(&args));
    let reference = args
        .reference
        .clone()
        .or_else(|| args.algorithms.first().map(|a| a.trim().to_string()))
        .unwrap_or_default();
    report.compare_with(&reference)?;
    if args.no_timings {
        report.drop_timings();
    }
    if let Some(dir) = &args.plot {
        plot::announce(&plot::write_study_pictures(dir, &report)?);
    }
    match args.scenario.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&report)?),
        Format::Text => {
            let objective = &loaded.scenario.spec().objective;
            print!(
                "{}",
                output::study_text(&report, objective.name(), objective.paper_reading())
            );
        }
        _ => return Err("--format geojson, qgc, kml and csv are for `plan` only".into()),
    }
    Ok(())
}

/// `--altitude-reading`, `--smoothness-unit` and `--penalty-reading`:
/// the paper profile's reading, changed where the command line says.
fn override_reading(spec: &mut ScenarioSpec, args: &ScenarioArgs) -> CliResult<()> {
    if args.altitude_reading.is_none()
        && args.smoothness_unit.is_none()
        && args.penalty_reading.is_none()
    {
        return Ok(());
    }
    let ObjectiveSpec::Paper(reading) = &mut spec.objective else {
        return Err(format!(
            "--altitude-reading, --smoothness-unit and --penalty-reading are for the paper \
             profile; this scenario uses {:?}",
            spec.objective.name()
        )
        .into());
    };
    if let Some(a) = args.altitude_reading {
        reading.altitude = a;
    }
    if let Some(u) = args.smoothness_unit {
        reading.smoothness_unit = u;
    }
    if let Some(p) = args.penalty_reading {
        reading.penalty = p;
    }
    Ok(())
}

/// What `study` runs: the command line's runs, seed, initialisation and
/// polishing over a loaded scenario's budget.
fn study_spec(
    args: &StudyArgs,
    loaded: &Loaded,
    algorithms: Vec<AlgorithmSpec>,
) -> CliResult<StudySpec> {
    let symmetries =
        Symmetry::parse_list(&args.symmetries).map_err(|e| format!("--symmetries: {e}"))?;
    Symmetry::check_study(loaded.scenario.spec(), &symmetries, args.runs)
        .map_err(|e| format!("--symmetries: {e}"))?;
    let (budget, budgets) = study_budget(args, &loaded.budget)?;
    let instances = match args.instances {
        None => Vec::new(),
        Some(count) => {
            let spec = InstancesSpec {
                count,
                seed: args.instance_seed,
            };
            spec.check("--instances")
                .map_err(|(_, message)| format!("--instances: {message}"))?;
            generate_instances(&loaded.scenario, &spec).map_err(|e| format!("--instances: {e}"))?
        }
    };
    Ok(StudySpec {
        algorithms,
        runs: args.runs,
        seed: args.seed,
        budget,
        initialization: args.scenario.initialization.into(),
        polish: args.polish,
        guided_share: args.scenario.guided_share,
        symmetries,
        budgets,
        instances,
    })
}

/// A study's budget and its several equal-evaluation budgets (ascending,
/// or none): by default equal evaluations, at `--evaluations`,
/// `--budgets`, or what the iterations nominally buy.
fn study_budget(args: &StudyArgs, loaded: &Budget) -> CliResult<(Budget, Vec<u64>)> {
    let given = loaded.max_evaluations.is_some() || !args.budgets.is_empty();
    if args.budget == BudgetArg::Iterations {
        return if given {
            Err("--budget iterations takes no --evaluations, --max-evaluations or --budgets".into())
        } else {
            Ok((loaded.clone(), Vec::new()))
        };
    }
    let mut budgets = args.budgets.clone();
    budgets.sort_unstable();
    let repeated = budgets.windows(2).any(|w| w[0] == w[1]);
    if budgets.len() > MAX_BUDGETS || budgets.contains(&0) || repeated {
        return Err(
            format!("--budgets: 1 to {MAX_BUDGETS} distinct budgets, each at least 1").into(),
        );
    }
    let largest = match (budgets.last(), loaded.max_evaluations) {
        (Some(&e), _) | (None, Some(e)) => e,
        (None, None) => (loaded.population as u64).saturating_mul(loaded.iterations as u64 + 1),
    };
    // Every iteration spends at least one evaluation.
    let iterations = usize::try_from(largest).map_err(|_| "the evaluation budget is too large")?;
    let budget = Budget::new(loaded.population, iterations.max(1)).with_max_evaluations(largest);
    if budgets.len() == 1 {
        budgets.clear();
    }
    Ok((budget, budgets))
}

/// The algorithms as the command line names them (variants included).
fn labels(args: &StudyArgs) -> Vec<String> {
    args.algorithms
        .iter()
        .map(|a| a.trim().to_string())
        .collect()
}

/// `study --suite real-terrain`: the study on every case of the suite,
/// one table of feasible runs and costs per algorithm × case.
fn suite_command(mut args: StudyArgs) -> CliResult<()> {
    let suite = args.suite.take().unwrap_or_default();
    if suite != "real-terrain" {
        return Err(format!("unknown suite {suite:?}; suites are real-terrain").into());
    }
    let algorithms = args
        .algorithms
        .iter()
        .map(|a| algorithm_variant(a))
        .collect::<CliResult<Vec<_>>>()?;
    if args.runs == 0 {
        return Err("--runs must be at least 1".into());
    }
    let mut reports = Vec::new();
    for case in real_terrain::SUITE {
        args.scenario.scenario = Some(case.to_string());
        let loaded = load(&args.scenario).map_err(|e| {
            format!("{case}: {e} (the suite reads its DEMs from RIDGELINE_DATA_DIR, default ../shared/data)")
        })?;
        let spec = study_spec(&args, &loaded, algorithms.clone())?;
        check_budget(&loaded, &algorithms, spec.tasks().len())?;
        let mut report = run_study(&plannable(&loaded)?, case, &spec)?;
        report.relabel(&labels(&args));
        if args.no_timings {
            report.drop_timings();
        }
        reports.push(report);
    }
    match args.scenario.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&reports)?),
        Format::Text => print!("{}", output::suite_text(&reports)),
        _ => return Err("--format geojson, qgc, kml and csv are for `plan` only".into()),
    }
    Ok(())
}

fn evaluate_command(args: EvaluateArgs) -> CliResult<()> {
    let loaded = load(&args.scenario)?;
    let text = std::fs::read_to_string(&args.path)
        .map_err(|e| format!("cannot read {}: {e}", args.path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not JSON: {e}", args.path.display()))?;
    let points = value.get("path").cloned().unwrap_or(value);
    let path: Vec<[f64; 3]> = serde_json::from_value(points).map_err(|e| {
        format!(
            "{}: expected [[x, y, z], ...] or {{\"path\": [...]}}: {e}",
            args.path.display()
        )
    })?;
    let report =
        evaluate_given_path(&loaded.scenario, &path).map_err(|e| format!("invalid path: {e}"))?;
    match args.scenario.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&report)?),
        Format::Text => print!("{}", output::report_text(&report)),
        _ => return Err("--format geojson, qgc, kml and csv are for `plan` only".into()),
    }
    Ok(())
}
