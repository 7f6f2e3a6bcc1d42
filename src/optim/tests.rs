//! End-to-end tests of the optimizer core through the public API.

use std::time::Instant;

use super::*;

/// Fixed non-zero shift for 10-D Rastrigin (inside [-5.12, 5.12]); ×15 for
/// Sphere (inside [-100, 100]).
const SHIFT: [f64; 10] = [1.3, -2.7, 3.1, -0.9, 2.2, -3.6, 0.7, -1.8, 2.9, -2.4];

fn sphere(shifted: bool) -> Sphere {
    let s = Sphere::new(10).unwrap();
    if shifted {
        s.shifted(SHIFT.iter().map(|v| v * 15.0).collect()).unwrap()
    } else {
        s
    }
}

fn rastrigin(shifted: bool) -> Rastrigin {
    let r = Rastrigin::new(10).unwrap();
    if shifted {
        r.shifted(SHIFT.to_vec()).unwrap()
    } else {
        r
    }
}

fn spec(name: &str) -> AlgorithmSpec {
    AlgorithmSpec::from_name(name).unwrap()
}

fn solve(problem: &dyn Problem, algorithm: &AlgorithmSpec, budget: &Budget, seed: u64) -> Outcome {
    run(problem, algorithm, budget, seed, &mut NoObserver).unwrap()
}

/// The outcome without its wall-clock time, for bit-for-bit comparisons.
fn timeless(mut o: Outcome) -> Outcome {
    o.elapsed_seconds = 0.0;
    o
}

// ---------------------------------------------------------------------------
// Convergence on Sphere and Rastrigin, 10-D, population 50, 500 iterations
// (25,050 evaluations; NQSMA 25,100), seeds 0..8.
//
// `hits` = seeds whose final cost is below 1e-8 (global optimum reached).
// Bounds are about 2-3x the levels measured over 20 seeds. Unshifted
// optima sit at the origin, where GWO/WOA/SCA-type and multiplicative
// updates are biased; the shifted variants expose that bias, and where an
// algorithm does not reach the optimum the bound states the level it does
// reach (see the comments).
// ---------------------------------------------------------------------------

const SEEDS: u64 = 8;
const HIT: f64 = 1e-8;

#[derive(Clone, Copy)]
struct Expect {
    median: f64,
    worst: f64,
    hits: usize,
}

const fn expect(median: f64, worst: f64, hits: usize) -> Expect {
    Expect {
        median,
        worst,
        hits,
    }
}

/// Sphere: every algorithm converges to (numerically) zero at the origin.
const SPHERE: Expect = expect(1e-30, 1e-30, 8);

fn check(name: &str, label: &str, problem: &dyn Problem, e: Expect) {
    let algorithm = spec(name);
    let budget = Budget::new(50, 500);
    let mut costs: Vec<f64> = (0..SEEDS)
        .map(|seed| solve(problem, &algorithm, &budget, seed).best_cost)
        .collect();
    costs.sort_by(f64::total_cmp);
    let median = costs[costs.len() / 2];
    let worst = costs[costs.len() - 1];
    let hits = costs.iter().filter(|&&c| c < HIT).count();
    assert!(
        median <= e.median && worst <= e.worst && hits >= e.hits,
        "{name} on {label}: median {median:e} (<= {:e}), worst {worst:e} (<= {:e}), \
         hits {hits} (>= {}); costs {costs:?}",
        e.median,
        e.worst,
        e.hits
    );
}

fn check_all(
    name: &str,
    sphere_shifted: Expect,
    rastrigin_plain: Expect,
    rastrigin_shifted: Expect,
) {
    check(name, "sphere", &sphere(false), SPHERE);
    check(name, "shifted sphere", &sphere(true), sphere_shifted);
    check(name, "rastrigin", &rastrigin(false), rastrigin_plain);
    check(
        name,
        "shifted rastrigin",
        &rastrigin(true),
        rastrigin_shifted,
    );
}

#[test]
fn nqsma_convergence() {
    check_all(
        "nqsma",
        // Does NOT converge on the shifted sphere: the sine-cosine phase
        // (|r3·leader − x| does not shrink unless the leader is at the
        // origin) and the multiplicative mutation are origin-biased; the
        // population contracts and stalls at ~0.1-10 (MTBO reaches 0).
        expect(3.0, 30.0, 0),
        // Reaches the global optimum on most seeds (measured 6/8).
        expect(HIT, 15.0, 5),
        // Shifted: local optima at ~6-15.
        expect(15.0, 30.0, 0),
    );
}

#[test]
fn mtbo_convergence() {
    check_all(
        "mtbo",
        // Reaches the shifted optimum to float resolution (0 measured).
        expect(1e-20, 1e-20, 8),
        // Never reaches Rastrigin's global optimum: local optima at ~3-15.
        expect(10.0, 20.0, 0),
        expect(15.0, 30.0, 0),
    );
}

#[test]
fn dbo_convergence() {
    check_all(
        "dbo",
        // ~1e-28: the float resolution around the shifted optimum.
        expect(1e-20, 1e-20, 8),
        // Global optimum on most seeds (measured 7/8; one at 28.9).
        expect(HIT, 45.0, 6),
        // Shifted: local optima at ~10-33.
        expect(30.0, 45.0, 0),
    );
}

#[test]
fn gwo_convergence() {
    check_all(
        "gwo",
        // Origin bias: 1e-80 at the origin but only ~1e-2 when shifted.
        expect(0.05, 0.1, 0),
        // Global optimum on some seeds (measured 4/8), others stall at 3-8.
        expect(10.0, 15.0, 3),
        // Shifted: local optima at ~9-26.
        expect(30.0, 45.0, 0),
    );
}

#[test]
fn woa_convergence() {
    check_all(
        "woa",
        // Origin bias: 1e-90 at the origin, but on the shifted sphere WOA
        // does not converge (~60-1300 after 500 iterations, from ~3e4 for
        // a random point). The bound only states that level.
        expect(2000.0, 3000.0, 0),
        // Reaches the global optimum on every seed (it lies at the origin).
        expect(HIT, HIT, 8),
        // Shifted: stuck at ~30-80.
        expect(80.0, 100.0, 0),
    );
}

// ---------------------------------------------------------------------------
// Determinism
// ---------------------------------------------------------------------------

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn same_seed_is_bit_identical_on_any_thread_count() {
    let problem = rastrigin(true);
    let budget = Budget::new(24, 40);
    for name in AlgorithmSpec::NAMES {
        let algorithm = spec(name);
        let one = in_pool(1, || timeless(solve(&problem, &algorithm, &budget, 42)));
        let four = in_pool(4, || timeless(solve(&problem, &algorithm, &budget, 42)));
        assert_eq!(one, four, "{name}: 1 vs 4 threads");
        let bits = |o: &Outcome| {
            o.best_position
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&one), bits(&four), "{name}");
        assert_eq!(one.best_cost.to_bits(), four.best_cost.to_bits(), "{name}");
        let again = timeless(solve(&problem, &algorithm, &budget, 42));
        assert_eq!(one, again, "{name}: rerun");
        let other = solve(&problem, &algorithm, &budget, 43);
        assert_ne!(
            one.best_position, other.best_position,
            "{name}: seeds 42 vs 43"
        );
    }
}

// ---------------------------------------------------------------------------
// Evaluation counting and the convergence record
// ---------------------------------------------------------------------------

#[test]
fn evaluation_counts_and_convergence_curve() {
    let problem = rastrigin(true);
    let (n, t) = (20usize, 30usize);
    let budget = Budget::new(n, t);
    let no_obl = AlgorithmSpec::Nqsma(NqsmaParams {
        refraction_opposition: false,
        ..NqsmaParams::default()
    });
    let cases = [
        (spec("mtbo"), n),
        (spec("nqsma"), 2 * n),
        (no_obl, n),
        (spec("dbo"), n),
        (spec("gwo"), n),
        (spec("woa"), n),
    ];
    for (algorithm, init) in cases {
        let name = algorithm.name();
        let o = solve(&problem, &algorithm, &budget, 7);
        assert_eq!(o.stop_reason, StopReason::IterationsCompleted, "{name}");
        assert_eq!(o.iterations, t, "{name}");
        assert_eq!(o.evaluations, (init + n * t) as u64, "{name}");
        assert_eq!(o.convergence.len(), t + 1, "{name}");
        for (k, p) in o.convergence.iter().enumerate() {
            assert_eq!(p.iteration, k, "{name}");
            assert_eq!(p.evaluations, (init + n * k) as u64, "{name}");
            assert!(!p.best_cost.is_nan(), "{name}");
        }
        for w in o.convergence.windows(2) {
            assert!(w[1].best_cost <= w[0].best_cost, "{name}: curve increases");
        }
        let last = o.convergence.last().unwrap();
        assert_eq!(last.best_cost, o.best_cost, "{name}");
        assert_eq!(problem.evaluate(&o.best_position), o.best_cost, "{name}");
        assert!(problem.bounds().contains(&o.best_position), "{name}");
    }
}

#[test]
fn context_counts_and_sanitizes() {
    struct Odd(Bounds);
    impl Problem for Odd {
        fn dimension(&self) -> usize {
            1
        }
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn evaluate(&self, x: &[f64]) -> f64 {
            if x[0] < 0.0 {
                f64::NAN
            } else {
                x[0]
            }
        }
    }
    let problem = Odd(Bounds::cube(1, -1.0, 1.0).unwrap());
    let mut ctx = Context::new(&problem, 1, 10);
    assert_eq!(ctx.evaluate(&[-0.5]), f64::INFINITY);
    let xs: Vec<Vec<f64>> = (0..100).map(|i| vec![i as f64 / 100.0 - 0.5]).collect();
    let costs = ctx.evaluate_batch(&xs);
    assert_eq!(ctx.evaluations(), 101);
    for (x, c) in xs.iter().zip(&costs) {
        if x[0] < 0.0 {
            assert_eq!(*c, f64::INFINITY);
        } else {
            assert_eq!(*c, x[0]);
        }
    }
}

// ---------------------------------------------------------------------------
// NQSMA: initialiser and ablation
// ---------------------------------------------------------------------------

#[test]
fn nqsma_initial_population_stays_in_box() {
    // Asymmetric box, so refraction opposites fall outside and are clipped.
    let bounds = Bounds::new(vec![0.0, -3.0, 10.0, 5.0], vec![4.0, 1.0, 50.0, 5.0]).unwrap();
    let problem = Sphere::with_bounds(bounds.clone()).unwrap();
    let mut engine = MtboEngine::new(NqsmaParams::default().strategies(), 40);
    let mut ctx = Context::new(&problem, 5, 10);
    engine.init(&mut ctx).unwrap();
    assert_eq!(ctx.evaluations(), 80);
    let pop = engine.population();
    assert_eq!(pop.len(), 40);
    for x in &pop.positions {
        assert!(bounds.contains(x), "{x:?}");
    }
    // Kept the best N of 2N, sorted.
    for w in pop.costs.windows(2) {
        assert!(w[0] <= w[1]);
    }
    assert_eq!(engine.best().1, pop.costs[0]);
}

#[test]
fn nqsma_with_all_switches_off_equals_mtbo_bit_for_bit() {
    let ablated = AlgorithmSpec::Nqsma(NqsmaParams::ablated());
    let mtbo = spec("mtbo");
    let budget = Budget::new(30, 60);
    let problems: [&dyn Problem; 3] = [
        &rastrigin(true),
        &sphere(false),
        &Rosenbrock::new(6).unwrap(),
    ];
    for problem in problems {
        for seed in [0, 1, 99] {
            let a = timeless(solve(problem, &ablated, &budget, seed));
            let b = timeless(solve(problem, &mtbo, &budget, seed));
            assert_eq!(a, b, "seed {seed}");
        }
    }
    // Any single switch changes the run.
    let default = timeless(solve(&rastrigin(true), &spec("nqsma"), &budget, 0));
    let plain = timeless(solve(&rastrigin(true), &mtbo, &budget, 0));
    assert_ne!(default, plain);
}

// ---------------------------------------------------------------------------
// Stopping rules and validation
// ---------------------------------------------------------------------------

#[test]
fn observer_stop_cancels_after_that_iteration() {
    let problem = sphere(true);
    for name in AlgorithmSpec::NAMES {
        let mut seen = Vec::new();
        let mut observer = |p: &Progress| {
            seen.push(p.iteration);
            if p.iteration == 3 {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let o = run(
            &problem,
            &spec(name),
            &Budget::new(10, 50),
            1,
            &mut observer,
        )
        .unwrap();
        assert_eq!(o.stop_reason, StopReason::Cancelled, "{name}");
        assert_eq!(o.iterations, 3, "{name}");
        assert_eq!(o.convergence.len(), 4, "{name}");
        assert_eq!(seen, vec![1, 2, 3], "{name}");
    }
}

#[test]
fn observer_sees_progress_and_last_iteration_completes() {
    let problem = sphere(false);
    let mut last = None;
    let mut observer = |p: &Progress| {
        last = Some(*p);
        Control::Stop
    };
    // A stop requested on the final iteration skips nothing.
    let o = run(
        &problem,
        &spec("gwo"),
        &Budget::new(10, 1),
        1,
        &mut observer,
    )
    .unwrap();
    assert_eq!(o.stop_reason, StopReason::IterationsCompleted);
    let p = last.unwrap();
    assert_eq!((p.iteration, p.max_iterations, p.evaluations), (1, 1, 20));
    assert_eq!(p.best_cost, o.best_cost);
}

#[test]
fn evaluation_budget_and_deadline_stop_runs() {
    let problem = rastrigin(false);
    for name in AlgorithmSpec::NAMES {
        let algorithm = spec(name);
        let budget = Budget::new(20, 1000).with_max_evaluations(500);
        let o = solve(&problem, &algorithm, &budget, 3);
        assert_eq!(o.stop_reason, StopReason::EvaluationBudget, "{name}");
        // Overshoot by at most one iteration (20 evaluations).
        assert!(
            o.evaluations >= 500 && o.evaluations < 520,
            "{name}: {}",
            o.evaluations
        );
        assert_eq!(o.convergence.len(), o.iterations + 1, "{name}");

        let past = Budget::new(20, 1000).with_deadline(Instant::now());
        let o = solve(&problem, &algorithm, &past, 3);
        assert_eq!(o.stop_reason, StopReason::Deadline, "{name}");
        assert_eq!(o.iterations, 0, "{name}");
        assert_eq!(o.convergence.len(), 1, "{name}");
        assert!(o.best_cost.is_finite(), "{name}");
    }
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    let problem = sphere(false);
    let bad = AlgorithmSpec::Nqsma(NqsmaParams {
        alpha: 1.3,
        ..NqsmaParams::default()
    });
    let err = run(&problem, &bad, &Budget::new(20, 10), 0, &mut NoObserver).unwrap_err();
    assert_eq!(
        err,
        OptimError::InvalidParameter {
            field: "nqsma.alpha".into(),
            message: "must be in (0, 1), got 1.3".into()
        }
    );
    let bad_k = AlgorithmSpec::Dbo(DboParams {
        k: -1.0,
        ..DboParams::default()
    });
    let err = run(&problem, &bad_k, &Budget::new(20, 10), 0, &mut NoObserver).unwrap_err();
    assert!(
        err.to_string().starts_with("dbo.k must be in [0, 1]"),
        "{err}"
    );

    for name in AlgorithmSpec::NAMES {
        let algorithm = spec(name);
        let min = algorithm.min_population();
        for n in 0..min {
            let err = run(
                &problem,
                &algorithm,
                &Budget::new(n, 10),
                0,
                &mut NoObserver,
            )
            .unwrap_err();
            assert!(
                matches!(err, OptimError::InvalidBudget { ref field, .. } if field == "population"),
                "{name} n={n}: {err}"
            );
        }
        // The minimum itself works.
        let o = solve(&problem, &algorithm, &Budget::new(min, 5), 0);
        assert_eq!(o.iterations, 5, "{name}");
        let err = run(
            &problem,
            &algorithm,
            &Budget::new(20, 0),
            0,
            &mut NoObserver,
        )
        .unwrap_err();
        assert!(err.to_string().starts_with("iterations"), "{name}: {err}");
        let zero = Budget::new(20, 5).with_max_evaluations(0);
        assert!(run(&problem, &algorithm, &zero, 0, &mut NoObserver).is_err());
        let huge = Budget::new(Budget::MAX_POPULATION + 1, 5);
        assert!(run(&problem, &algorithm, &huge, 0, &mut NoObserver).is_err());
    }

    struct Mismatch(Bounds);
    impl Problem for Mismatch {
        fn dimension(&self) -> usize {
            3
        }
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn evaluate(&self, _: &[f64]) -> f64 {
            0.0
        }
    }
    let mismatch = Mismatch(Bounds::cube(2, 0.0, 1.0).unwrap());
    let err = run(
        &mismatch,
        &spec("woa"),
        &Budget::new(10, 5),
        0,
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        OptimError::DimensionMismatch {
            expected: 3,
            found: 2,
            ..
        }
    ));
}

// ---------------------------------------------------------------------------
// Infinite and NaN costs
// ---------------------------------------------------------------------------

/// Shifted sphere that is +inf on half the box (x0 > 0); its optimum
/// (x0 = -30) is in the feasible half. Optionally NaN on a further slab.
struct HalfInfinite {
    inner: Sphere,
    nan_slab: bool,
}

impl Problem for HalfInfinite {
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn bounds(&self) -> &Bounds {
        self.inner.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        if x[0] > 0.0 {
            f64::INFINITY
        } else if self.nan_slab && x[1] > 50.0 {
            f64::NAN
        } else {
            self.inner.evaluate(x)
        }
    }
}

#[test]
fn infinite_costs_produce_no_nan_and_still_converge() {
    let mut shift = vec![10.0; 5];
    shift[0] = -30.0;
    for nan_slab in [false, true] {
        let problem = HalfInfinite {
            inner: Sphere::new(5).unwrap().shifted(shift.clone()).unwrap(),
            nan_slab,
        };
        for name in AlgorithmSpec::NAMES {
            for seed in 0..3 {
                let o = solve(&problem, &spec(name), &Budget::new(30, 300), seed);
                assert!(o.best_position.iter().all(|v| v.is_finite()), "{name}");
                assert!(
                    o.convergence.iter().all(|p| !p.best_cost.is_nan()),
                    "{name}"
                );
                // WOA is origin-biased and converges slowly when shifted
                // (see woa_convergence); the others reach the optimum.
                let tolerance = if *name == "woa" { 50.0 } else { 1.0 };
                assert!(
                    o.best_cost < tolerance,
                    "{name} seed {seed} nan_slab {nan_slab}: {}",
                    o.best_cost
                );
            }
        }
    }
}

#[test]
fn all_infinite_problem_runs_without_nan() {
    struct Wall(Bounds);
    impl Problem for Wall {
        fn dimension(&self) -> usize {
            self.0.dimension()
        }
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn evaluate(&self, _: &[f64]) -> f64 {
            f64::INFINITY
        }
    }
    let problem = Wall(Bounds::cube(4, -1.0, 1.0).unwrap());
    for name in AlgorithmSpec::NAMES {
        let o = solve(&problem, &spec(name), &Budget::new(10, 20), 0);
        assert_eq!(o.best_cost, f64::INFINITY, "{name}");
        assert_eq!(o.best_position.len(), 4, "{name}");
        assert!(problem.bounds().contains(&o.best_position), "{name}");
        assert_eq!(o.iterations, 20, "{name}");
    }
}

#[test]
fn outcome_serializes_with_snake_case_stop_reason() {
    let o = solve(&sphere(false), &spec("mtbo"), &Budget::new(10, 3), 0);
    let json = serde_json::to_value(&o).unwrap();
    assert_eq!(json["stop_reason"], "iterations_completed");
    assert_eq!(json["convergence"].as_array().unwrap().len(), 4);
    let back: Outcome = serde_json::from_value(json).unwrap();
    assert_eq!(back.stop_reason, o.stop_reason);
    assert_eq!(back.evaluations, o.evaluations);
}

#[test]
fn extreme_boxes_do_not_panic_or_leave_the_box() {
    // `hi − lo` overflows to +inf; a zero-width dimension is also allowed.
    let wide = Bounds::new(vec![-1e308, 0.0, 2.0], vec![1e308, 1.0, 2.0]).unwrap();
    let problem = Sphere::with_bounds(wide.clone()).unwrap();
    for name in AlgorithmSpec::NAMES {
        let o = solve(&problem, &spec(name), &Budget::new(8, 10), 0);
        assert!(
            wide.contains(&o.best_position),
            "{name}: {:?}",
            o.best_position
        );
        assert!(!o.best_cost.is_nan(), "{name}");
    }
}

// ---------------------------------------------------------------------------
// Reference-code variants
// ---------------------------------------------------------------------------

/// Best costs (as bits) of seeded default runs, recorded before the
/// reference-code variants were added: the defaults draw the same random
/// numbers in the same order, so they must not change by a single bit.
/// Shifted 10-D Rastrigin, N 30, T 60, seed 11; shifted Sphere, N 50, T 40,
/// seed 5.
const RECORDED_DEFAULT_COSTS: [(&str, u64, u64); 8] = [
    ("nqsma", 0x4045ff2b5201057d, 0x40334d9c21e4e10a),
    ("mtbo", 0x4033e49fc36fc3da, 0x4019ed59af12e89d),
    ("dbo", 0x403fba42093bf1e8, 0x40140ec67635d5dd),
    ("gwo", 0x404696999b9538cc, 0x3fd799776d5ec98c),
    ("woa", 0x40474078dc3d550e, 0x4094d1a386429425),
    ("spso", 0x402dfd6235b76644, 0x3ff4c765a41a67f6),
    ("cmaes", 0x4046122176fe4b74, 0x3fe1a7cf4ddcba11),
    ("lshade", 0x404214d952f3b803, 0x405e17fc59773f9e),
];

#[test]
fn default_parameters_reproduce_the_recorded_best_costs() {
    let (rastrigin, sphere) = (rastrigin(true), sphere(true));
    for (name, rastrigin_bits, sphere_bits) in RECORDED_DEFAULT_COSTS {
        let cases: [(&dyn Problem, Budget, u64, u64); 2] = [
            (&rastrigin, Budget::new(30, 60), 11, rastrigin_bits),
            (&sphere, Budget::new(50, 40), 5, sphere_bits),
        ];
        for (problem, budget, seed, bits) in cases {
            let cost = solve(problem, &spec(name), &budget, seed).best_cost;
            assert_eq!(
                cost.to_bits(),
                bits,
                "{name}: {cost:e} vs recorded {:e}",
                f64::from_bits(bits)
            );
        }
    }
}

/// Every reference-code variant, as a request would name it.
fn variants() -> Vec<AlgorithmSpec> {
    [
        r#"{"name": "woa", "spiral_l": "reference"}"#,
        r#"{"name": "woa", "random_whale": "per_dimension"}"#,
        r#"{"name": "dbo", "group_split": "reference"}"#,
        r#"{"name": "gwo", "leader_update": "replace"}"#,
        r#"{"name": "nqsma", "sel0_orbit": "per_coordinate"}"#,
    ]
    .iter()
    .map(|json| serde_json::from_str(json).unwrap())
    .collect()
}

#[test]
fn every_variant_changes_the_run_and_stays_deterministic() {
    let problem = rastrigin(true);
    let budget = Budget::new(50, 30);
    for variant in variants() {
        let name = variant.name();
        let default = timeless(solve(&problem, &spec(name), &budget, 2));
        let one = in_pool(1, || timeless(solve(&problem, &variant, &budget, 2)));
        let four = in_pool(4, || timeless(solve(&problem, &variant, &budget, 2)));
        assert_eq!(one, four, "{variant:?}: 1 vs 4 threads");
        assert_ne!(one.best_position, default.best_position, "{variant:?}");
        assert_eq!(one.evaluations, default.evaluations, "{variant:?}");
    }
}

#[test]
fn every_variant_converges_on_sphere() {
    // Unshifted Sphere, where each default reaches float resolution.
    for variant in variants() {
        let costs: Vec<f64> = (0..3)
            .map(|seed| solve(&sphere(false), &variant, &Budget::new(50, 500), seed).best_cost)
            .collect();
        assert!(costs.iter().all(|&c| c < HIT), "{variant:?}: {costs:?}");
    }
}
