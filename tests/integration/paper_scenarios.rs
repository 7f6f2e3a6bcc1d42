//! The paper's scenarios: every algorithm finds feasible paths in every
//! seeded run, and results do not depend on the thread count.

use ridgeline::optim::{AlgorithmSpec, Budget};
use ridgeline::planning::{
    plan, preset, run_study, run_study_with, Initialization, PlanSettings, Planner, Scenario,
    StudySpec,
};
use ridgeline::terrain;
use std::sync::Arc;

fn problem(name: &str) -> Planner {
    let p = preset(name).expect("preset");
    let t = terrain::builtin("paper").expect("paper terrain");
    Planner::new(Arc::new(
        Scenario::new(p.scenario, Arc::new(t)).expect("valid preset"),
    ))
    .expect("planner")
}

fn algorithms(names: &[&str]) -> Vec<AlgorithmSpec> {
    names
        .iter()
        .map(|n| AlgorithmSpec::from_name(n).expect("known"))
        .collect()
}

/// The paper tables of docs/science.md, as the binary before the guided start
/// printed them (tests/fixtures/paper-random-final-costs.json).
fn recorded_final_costs(scenario: &str, algorithm: &str) -> Vec<f64> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/paper-random-final-costs.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    serde_json::from_value(v[scenario][algorithm].clone()).expect("20 costs")
}

/// The paper's study with `--initialization random` (the paper's own
/// setting) still reproduces those numbers bit for bit: all eight
/// algorithms, 20 runs each, on both presets. (The paper's five also run in
/// the feasibility tests below; the other three run here.)
#[test]
fn random_initialization_reproduces_the_recorded_paper_studies_bit_for_bit() {
    for name in ["paper-s1", "paper-s2"] {
        let spec = StudySpec {
            algorithms: algorithms(&["spso", "cmaes", "lshade"]),
            runs: 20,
            seed: 1,
            budget: Budget::new(50, 200),
            initialization: Initialization::Random,
            polish: false,
            guided_share: ridgeline::planning::GUIDED_SHARE,
            symmetries: ridgeline::planning::Symmetry::identity_only(),
            budgets: Vec::new(),
            instances: Vec::new(),
        };
        let report = run_study(&problem(name), name, &spec).expect("study");
        for a in &report.algorithms {
            let recorded = recorded_final_costs(name, &a.algorithm);
            let bits = |v: &[f64]| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&a.final_costs),
                bits(&recorded),
                "{name} {}",
                a.algorithm
            );
        }
    }
}

fn assert_all_feasible(name: &str) {
    let spec = StudySpec {
        algorithms: algorithms(AlgorithmSpec::PAPER_NAMES),
        runs: 20,
        seed: 1,
        budget: Budget::new(50, 200),
        initialization: Initialization::Random,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: ridgeline::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let report = run_study(&problem(name), name, &spec).expect("study");
    for a in &report.algorithms {
        assert_eq!(
            a.feasible_runs, 20,
            "{name}: {} found feasible paths in only {}/20 runs (worst {})",
            a.algorithm, a.feasible_runs, a.worst
        );
        assert!(
            a.worst < 1000.0,
            "{name}: {} worst {} carries a penalty",
            a.algorithm,
            a.worst
        );
        assert_eq!(a.mean_convergence.len(), 201);
        let recorded = recorded_final_costs(name, &a.algorithm);
        let bits = |v: &[f64]| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&a.final_costs),
            bits(&recorded),
            "{name} {}: the paper study no longer reproduces",
            a.algorithm
        );
    }
}

#[test]
fn paper_s1_every_algorithm_feasible_in_20_of_20_runs() {
    assert_all_feasible("paper-s1");
}

#[test]
fn paper_s2_every_algorithm_feasible_in_20_of_20_runs() {
    assert_all_feasible("paper-s2");
}

#[test]
fn presets_block_the_straight_line() {
    for name in ["paper-s1", "paper-s2"] {
        let planner = problem(name);
        let p = planner.problem();
        let s = p.scenario();
        // Waypoints evenly along the straight start–goal line.
        let n = s.waypoints();
        let line: Vec<_> = (1..=n)
            .map(|k| s.start() + (s.goal() - s.start()) * (k as f64 / (n + 1) as f64))
            .collect();
        let x = p.encode(&line);
        assert_eq!(p.decode(&x)[1..=n], line[..], "encode/decode round trip");
        let report = p.report(&x);
        assert!(
            !report.feasibility.feasible,
            "{name}: straight line is feasible"
        );
        assert!(report
            .feasibility
            .violations
            .iter()
            .any(|v| v.constraint == "obstacles"));
    }
}

#[test]
fn uav_plans_are_identical_on_1_and_4_threads() {
    let p = problem("paper-s2");
    for spec in algorithms(AlgorithmSpec::NAMES) {
        // A job's pipeline: guided start, optimizer, polishing.
        let settings = PlanSettings::job(spec.clone(), Budget::new(30, 40), 42);
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| plan(&p, &settings, &mut ridgeline::optim::NoObserver))
                .expect("plan")
        };
        let (mut one, mut four) = (on(1), on(4));
        one.elapsed_seconds = 0.0;
        four.elapsed_seconds = 0.0;
        assert_eq!(one, four, "{} differs across thread counts", spec.name());
    }
}

#[test]
fn a_stopped_study_ends_early_without_a_table() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let p = problem("paper-s1");
    let spec = StudySpec {
        algorithms: algorithms(&["gwo", "woa"]),
        runs: 3,
        seed: 1,
        // Long enough that an unstopped study would take minutes.
        budget: Budget::new(30, 1_000_000),
        initialization: Initialization::Guided,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: ridgeline::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let finished = AtomicUsize::new(0);
    let on_run = |_: &ridgeline::planning::PlanResult| {
        finished.fetch_add(1, Ordering::Relaxed);
    };
    let started = std::time::Instant::now();
    let checks = AtomicUsize::new(0);
    // Stops after a few hundred iterations' worth of checks.
    let stop = || checks.fetch_add(1, Ordering::Relaxed) > 500;
    let report = run_study_with(&p, "paper-s1", &spec, &on_run, &stop).expect("valid study");
    assert!(report.is_none(), "a stopped study has no table");
    assert_eq!(finished.load(Ordering::Relaxed), 0, "no run completed");
    assert!(started.elapsed().as_secs() < 60, "stopped promptly");

    // Never stopped: the same table as run_study.
    let short = StudySpec {
        budget: Budget::new(10, 5),
        ..spec
    };
    let mut with = run_study_with(&p, "paper-s1", &short, &|_| {}, &|| false)
        .expect("study")
        .expect("table");
    let mut plain = run_study(&p, "paper-s1", &short).expect("study");
    for row in with
        .algorithms
        .iter_mut()
        .chain(plain.algorithms.iter_mut())
    {
        row.mean_seconds = None;
    }
    assert_eq!(with, plain);
}
