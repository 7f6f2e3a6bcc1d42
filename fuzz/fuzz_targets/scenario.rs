//! Scenario JSON → a validated scenario over the built-in paper terrain →
//! the UAV problem, with its objective evaluated at the corners and the
//! centre of its box: errors are fine, panics are not.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::optim::Problem;
use ridgeline::planning::{Scenario, ScenarioSpec, UavProblem};
use std::sync::{Arc, OnceLock};

fn paper() -> Arc<ridgeline::terrain::Terrain> {
    static PAPER: OnceLock<Arc<ridgeline::terrain::Terrain>> = OnceLock::new();
    Arc::clone(PAPER.get_or_init(|| Arc::new(ridgeline::terrain::paper())))
}

fuzz_target!(|data: &[u8]| {
    let Ok(spec) = serde_json::from_slice::<ScenarioSpec>(data) else {
        return;
    };
    let Ok(scenario) = Scenario::new(spec, paper()) else {
        return;
    };
    let Ok(problem) = UavProblem::new(Arc::new(scenario)) else {
        return;
    };
    let bounds = problem.bounds();
    let centre: Vec<f64> = bounds
        .lower()
        .iter()
        .zip(bounds.upper())
        .map(|(lo, hi)| 0.5 * (lo + hi))
        .collect();
    for x in [bounds.lower(), bounds.upper(), &centre] {
        let _ = problem.evaluate(x);
    }
    let _ = problem.report(&centre);
});
