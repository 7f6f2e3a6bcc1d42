//! Which optimizers are equivariant under the square's symmetries: run on
//! the paper scenario (`paper-s1`) and on its mirror image (x → 1000 − x),
//! an exactly equivalent problem, their final costs must come from the
//! same distribution.
//!
//! Algorithms that draw their random numbers per coordinate (MTBO, GWO,
//! CMA-ES, L-SHADE, SPSO) treat every axis alike, so the mirror changes
//! nothing but which draws land where. WOA moves every coordinate of a
//! whale with one scalar A, C and l, which pulls the decision vector onto
//! the search box's diagonal; in paper-s1 that diagonal lies near the
//! start–goal bisector, and mirroring moves it away (issue 11).
//!
//! Each check is one study with `symmetries: [identity, mirror_x]`, so the
//! even runs plan the scenario and the odd ones its mirror image, with
//! seeds of their own; the two halves are compared with the two-sided
//! rank-sum test. Initial populations are random (the paper's setting),
//! so that only the algorithms are compared.

use super::statistics::rank_sum_test;
use super::{preset, run_study, Initialization, Planner, StudySpec, Symmetry, GUIDED_SHARE};
use crate::optim::{AlgorithmSpec, Budget};
use std::sync::Arc;

/// Per algorithm: (name, p-value, mean cost as given, mean cost mirrored).
fn mirror_test(
    names: &[&str],
    population: usize,
    iterations: usize,
    runs_per_frame: usize,
    seed: u64,
) -> Vec<(String, f64, f64, f64)> {
    let scenario = preset("paper-s1")
        .and_then(|p| p.build())
        .expect("paper-s1");
    let planner = Planner::new(Arc::new(scenario)).expect("planner");
    let spec = StudySpec {
        algorithms: names
            .iter()
            .map(|n| AlgorithmSpec::from_name(n).expect("known algorithm"))
            .collect(),
        runs: 2 * runs_per_frame,
        seed,
        budget: Budget::new(population, iterations),
        initialization: Initialization::Random,
        guided_share: GUIDED_SHARE,
        polish: false,
        symmetries: vec![Symmetry::Identity, Symmetry::MirrorX],
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let report = run_study(&planner, "paper-s1", &spec).expect("study");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    report
        .algorithms
        .iter()
        .map(|row| {
            let (mut given, mut mirrored) = (Vec::new(), Vec::new());
            for (run, &cost) in row.final_costs.iter().enumerate() {
                match spec.run_symmetry(run) {
                    Symmetry::Identity => given.push(cost),
                    _ => mirrored.push(cost),
                }
            }
            let p = rank_sum_test(&given, &mirrored).expect("two samples");
            (
                row.algorithm.clone(),
                p.p_value,
                mean(&given),
                mean(&mirrored),
            )
        })
        .collect()
}

fn print(rows: &[(String, f64, f64, f64)]) {
    for (name, p, given, mirrored) in rows {
        println!("{name:>7}: p = {p:.3e}, mean {given:.1} as given, {mirrored:.1} mirrored");
    }
}

/// The CI check, at a small budget (population 20, 30 iterations, 16 runs
/// per frame; about a second): the equivariant algorithms are
/// indistinguishable under the mirror (p > 0.01), and WOA, the negative
/// control, is not (p < 0.01; measured 1.9e-5, its mean cost 421 as given
/// and 744 mirrored), which shows the test can tell. An algorithm that
/// stopped treating the axes alike would shift its costs and fail here.
#[test]
fn equivariant_algorithms_end_alike_on_the_mirrored_paper_scenario() {
    let rows = mirror_test(
        &["mtbo", "gwo", "cmaes", "lshade", "spso", "woa"],
        20,
        30,
        16,
        1,
    );
    print(&rows);
    for (name, p, given, mirrored) in &rows {
        if name == "woa" {
            assert!(
                *p < 0.01,
                "WOA no longer tells the frames apart: p = {p:.2e} (mean {given} vs {mirrored})"
            );
        } else {
            assert!(
                *p > 0.01,
                "{name} is not equivariant under mirror_x: p = {p:.2e} (mean {given} vs {mirrored})"
            );
        }
    }
}

/// The mirror test of all eight algorithms at a budget of your choice, for
/// the table in docs/science.md: `RIDGELINE_MIRROR_BUDGET=population,iterations,runs,seed
/// cargo test --lib mirror_test_of_every_algorithm -- --ignored --nocapture`
/// (runs per frame; default 20,30,16,1, the CI check's study).
#[test]
#[ignore = "a measurement: prints p-values, asserts nothing"]
fn mirror_test_of_every_algorithm() {
    let budget = std::env::var("RIDGELINE_MIRROR_BUDGET").unwrap_or_else(|_| "20,30,16,1".into());
    let n: Vec<usize> = budget
        .split(',')
        .map(|v| v.trim().parse().expect("population,iterations,runs,seed"))
        .collect();
    let started = std::time::Instant::now();
    let seed = n.get(3).map_or(1, |&s| s as u64);
    print(&mirror_test(AlgorithmSpec::NAMES, n[0], n[1], n[2], seed));
    println!("({budget}: {:.1} s)", started.elapsed().as_secs_f64());
}
