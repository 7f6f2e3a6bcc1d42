//! The objective's shortcuts (whole segments skipped by the height pyramid,
//! corners judged without trigonometry) change no bit of any measure, on
//! what the optimizers really evaluate: every evaluation of whole runs of
//! every algorithm is measured with and without them.

use super::dynamics::corner_pass_with;
use super::presets::preset;
use super::sampling::walk;
use super::UavProblem;
use crate::optim::{run, AlgorithmSpec, Bounds, Budget, NoObserver, Problem};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The problem, checking both ways at every evaluation.
struct Checked {
    problem: UavProblem,
    evaluations: AtomicUsize,
}

impl Problem for Checked {
    fn dimension(&self) -> usize {
        self.problem.dimension()
    }
    fn bounds(&self) -> &Bounds {
        self.problem.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        let points = self.problem.decode(x);
        let s = self.problem.scenario();
        let (fast, plain) = (walk::<true>(s, &points), walk::<false>(s, &points));
        for (a, b) in [
            (fast.terrain, plain.terrain),
            (fast.obstacles, plain.obstacles),
            (fast.altitude, plain.altitude),
        ] {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b} on {points:?}");
        }
        let (fast, plain) = (
            corner_pass_with::<true>(&points, s.vehicle()),
            corner_pass_with::<false>(&points, s.vehicle()),
        );
        assert_eq!(fast, plain, "on {points:?}");
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        self.problem.evaluate(x)
    }
}

fn checked(name: &str) -> Checked {
    let scenario = preset(name).and_then(|p| p.build()).expect("preset");
    Checked {
        problem: UavProblem::new(Arc::new(scenario)).expect("problem"),
        evaluations: AtomicUsize::new(0),
    }
}

#[test]
fn shortcuts_change_no_bit_on_real_runs() {
    for name in ["paper-s1", "paper-s2", "real-jacksboro-agl"] {
        let problem = checked(name);
        for algorithm in AlgorithmSpec::NAMES {
            let spec = AlgorithmSpec::from_name(algorithm).expect("algorithm");
            for seed in [1, 2] {
                run(&problem, &spec, &Budget::new(30, 60), seed, &mut NoObserver).expect("run");
            }
        }
        assert!(problem.evaluations.load(Ordering::Relaxed) > 20_000);
    }
}
