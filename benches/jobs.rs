//! One paper-sized job (population 50 × 200 iterations ≈ 10,000 evaluations)
//! per algorithm on `paper-s1`, and the same job on a trivially cheap
//! objective (30-D Sphere) to measure the optimizer's own bookkeeping.
//!
//! `cargo bench --bench jobs`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ridgeline::optim::{run, AlgorithmSpec, Budget, NoObserver, Problem, Sphere};
use ridgeline::planning::presets::preset;
use ridgeline::planning::{Scenario, UavProblem};
use ridgeline::terrain;
use std::sync::Arc;

fn paper_s1() -> UavProblem {
    let p = preset("paper-s1").expect("preset");
    let t = terrain::builtin("paper").expect("paper terrain");
    UavProblem::new(Arc::new(
        Scenario::new(p.scenario, Arc::new(t)).expect("scenario"),
    ))
    .expect("problem")
}

fn jobs(c: &mut Criterion) {
    // One thread: the figures are per-job costs, free of scheduling noise.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let uav = paper_s1();
    let sphere = Sphere::new(uav.dimension()).expect("sphere");
    let budget = Budget::new(50, 200);
    let mut group = c.benchmark_group("job");
    group.sample_size(20);
    for name in AlgorithmSpec::NAMES {
        let spec = AlgorithmSpec::from_name(name).expect("algorithm");
        for (label, problem) in [("paper-s1", &uav as &dyn Problem), ("sphere30", &sphere)] {
            group.bench_with_input(BenchmarkId::new(*name, label), &spec, |b, spec| {
                b.iter(|| {
                    pool.install(|| run(problem, spec, &budget, 1, &mut NoObserver))
                        .expect("run")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, jobs);
criterion_main!(benches);
