//! One paper-sized job (population 50 × 200 iterations ≈ 10,000 evaluations)
//! per algorithm on `paper-s1`, and the same job on a trivially cheap
//! objective (30-D Sphere) to measure the optimizer's own bookkeeping.
//!
//! `cargo bench --bench jobs`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ridgeline::optim::{run, AlgorithmSpec, Budget, NoObserver, Problem, Sphere};
use ridgeline::planning::{preset, Scenario, UavProblem};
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

/// The pipeline's own stages against a whole default job (guided start,
/// 50 × 200 NQSMA, polishing) on one thread: the guided route (grid
/// search, altitudes, exact checks, fitting) and the polishing pass.
fn pipeline(c: &mut Criterion) {
    use ridgeline::planning::{
        evaluation_allowance, plan, polish, GuidedRoute, PlanSettings, Planner,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    for name in [
        "paper-s1",
        "real-jacksboro-agl",
        "real-christmas-agl",
        "real-olinda-tower",
    ] {
        let scenario = Arc::new(preset(name).and_then(|p| p.build()).expect("preset"));
        let planner = Planner::new(Arc::clone(&scenario)).expect("planner");
        let objective = planner.problem().objective();
        let n = scenario.waypoints();
        group.bench_function(BenchmarkId::new("guided_route", name), |b| {
            b.iter(|| GuidedRoute::plan(&scenario).fit(&scenario, objective, n))
        });
        let settings = PlanSettings {
            polish: false,
            ..PlanSettings::job(AlgorithmSpec::default(), Budget::new(50, 200), 1)
        };
        let optimized = plan(&planner, &settings, &mut NoObserver).expect("plan");
        let points: Vec<_> = optimized
            .path
            .iter()
            .map(|q| ridgeline::planning::Point::new(q[0], q[1], q[2]))
            .collect();
        let allowance = evaluation_allowance(optimized.evaluations);
        group.bench_function(BenchmarkId::new("polish", name), |b| {
            b.iter(|| polish(&scenario, objective, &points, allowance))
        });
        group.bench_function(BenchmarkId::new("default_job", name), |b| {
            b.iter(|| {
                // A fresh planner: the job plans its guided route too.
                let planner = Planner::new(Arc::clone(&scenario)).expect("planner");
                let settings = PlanSettings::job(AlgorithmSpec::default(), Budget::new(50, 200), 1);
                pool.install(|| plan(&planner, &settings, &mut NoObserver))
                    .expect("plan")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, jobs, pipeline);
criterion_main!(benches);
