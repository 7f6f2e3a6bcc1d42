//! Objective evaluations per second on the paper scenarios.
//!
//! `cargo bench --bench objective`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridgeline::optim::Problem;
use ridgeline::planning::presets::preset;
use ridgeline::planning::{Scenario, UavProblem};
use ridgeline::terrain;
use std::sync::Arc;

fn problem(name: &str) -> UavProblem {
    let p = preset(name).expect("preset");
    let t = terrain::builtin("paper").expect("paper terrain");
    UavProblem::paper(Arc::new(
        Scenario::new(p.scenario, Arc::new(t)).expect("scenario"),
    ))
    .expect("problem")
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

fn evaluations(c: &mut Criterion) {
    let mut group = c.benchmark_group("objective");
    group.throughput(Throughput::Elements(1000));
    for name in ["paper-s1", "paper-s2"] {
        let p = problem(name);
        let xs = candidates(&p);
        group.bench_with_input(BenchmarkId::new("random_1000", name), &xs, |b, xs| {
            b.iter(|| xs.iter().map(|x| p.evaluate(black_box(x))).sum::<f64>())
        });
    }
    group.finish();
}

criterion_group!(benches, evaluations);
criterion_main!(benches);
