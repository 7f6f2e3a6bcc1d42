//! Objective evaluations per second on the paper scenarios.
//!
//! `cargo bench --bench objective`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridgeline::optim::{AlgorithmSpec, Budget, NoObserver, Problem};
use ridgeline::planning::{plan, preset, Initialization, PlanSettings, Planner, Point, UavProblem};
use std::sync::Arc;

fn problem(name: &str) -> UavProblem {
    let scenario = preset(name).and_then(|p| p.build()).expect("preset");
    UavProblem::new(Arc::new(scenario)).expect("problem")
}

/// 1000 random candidates in the box: what an optimizer's early population sees.
fn candidates(p: &UavProblem) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let b = p.bounds();
    (0..1000)
        .map(|_| {
            (0..p.dimension())
                .map(|j| rng.random_range(b.lower()[j]..=b.upper()[j]))
                .collect()
        })
        .collect()
}

/// 1000 small perturbations of a converged plan: what a late population sees.
fn near_optimum(name: &str) -> Vec<Vec<f64>> {
    // The paper's setting (random start, no polishing): the benchmark's
    // plan is the same as before the guided start existed.
    let settings = PlanSettings {
        initialization: Initialization::Random,
        polish: false,
        ..PlanSettings::job(
            AlgorithmSpec::from_name("gwo").expect("gwo"),
            Budget::new(50, 200),
            1,
        )
    };
    let planner = Planner::from_problem(problem(name));
    let best = plan(&planner, &settings, &mut NoObserver).expect("plan");
    let p = planner.problem();
    let points: Vec<Point> = best.path[1..best.path.len() - 1]
        .iter()
        .map(|q| Point::new(q[0], q[1], q[2]))
        .collect();
    let x = p.encode(&points);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    (0..1000)
        .map(|_| {
            x.iter()
                .map(|v| (v + rng.random_range(-0.01..0.01)).clamp(-1.0, 1.0))
                .collect()
        })
        .collect()
}

fn evaluations(c: &mut Criterion) {
    let mut group = c.benchmark_group("objective");
    group.throughput(Throughput::Elements(1000));
    for name in ["paper-s1", "paper-s2"] {
        let p = problem(name);
        for (label, xs) in [
            ("random_1000", candidates(&p)),
            ("near_optimum_1000", near_optimum(name)),
        ] {
            group.bench_with_input(BenchmarkId::new(label, name), &xs, |b, xs| {
                b.iter(|| xs.iter().map(|x| p.evaluate(black_box(x))).sum::<f64>())
            });
        }
    }
    // The SPSO benchmark's profile: no terrain sampling, 6 threats × 11 segments.
    let p = problem("spso-christmas");
    group.bench_with_input(
        BenchmarkId::new("random_1000", "spso-christmas"),
        &candidates(&p),
        |b, xs| b.iter(|| xs.iter().map(|x| p.evaluate(black_box(x))).sum::<f64>()),
    );
    group.finish();
}

criterion_group!(benches, evaluations);
criterion_main!(benches);
