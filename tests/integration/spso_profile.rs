//! The SPSO benchmark's profile, term by term, against known values.

use ridgeline::planning::{
    evaluate_given_path, preset, AltitudeLimits, AltitudeReference, EncodingKind, ObjectiveSpec,
    Obstacle, Scenario, ScenarioSpec, SpsoCostParams, UavProblem, VehicleLimits, Weights,
};
use ridgeline::terrain::{self, Terrain};
use std::sync::Arc;

fn christmas() -> Scenario {
    let p = preset("spso-christmas").expect("ChrismasTerrain.tif in ../shared/data");
    let t = terrain::builtin("spso-christmas").expect("terrain");
    Scenario::new(p.scenario, Arc::new(t)).expect("valid preset")
}

fn term(report: &ridgeline::planning::PathReport, name: &str) -> f64 {
    report
        .breakdown
        .terms
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no term {name}"))
        .value
}

#[test]
fn straight_line_at_150_m_has_the_known_length_and_collides() {
    let s = christmas();
    let t = s.terrain();
    let (a, b) = (s.start(), s.goal());
    let path: Vec<[f64; 3]> = (0..=11)
        .map(|k| {
            let f = k as f64 / 11.0;
            let (x, y) = (a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f);
            [x, y, 150.0 + t.height_nearest(x, y)]
        })
        .collect();
    let r = evaluate_given_path(&s, &path).expect("valid path");
    let j1 = term(&r, "length");
    assert!((j1 - 934.0).abs() < 0.05, "J1 = {j1}");
    assert_eq!(term(&r, "threats"), f64::INFINITY);
    assert_eq!(term(&r, "altitude"), 0.0);
    assert_eq!(r.breakdown.total, f64::INFINITY);
    assert!(!r.feasibility.feasible);
    assert_eq!(r.feasibility.violations[0].constraint, "threats");
}

/// Flat ground at 0 in the benchmark's frame (201 × 201 grid indices) with
/// one threat, so that every term has a hand-computed value.
fn flat_scenario() -> Scenario {
    let t = Terrain::new("flat", 201, 201, 1.0, (1.0, 1.0), vec![0.0; 201 * 201]).unwrap();
    let spec = ScenarioSpec {
        terrain: "flat".into(),
        start: [11.0, 11.0, 150.0],
        goal: [191.0, 11.0, 150.0],
        waypoints: 2.into(),
        obstacles: vec![Obstacle::Cylinder {
            center: [100.0, 100.0],
            radius: 20.0,
            top: None,
        }],
        altitude: AltitudeLimits {
            reference: AltitudeReference::AboveGround,
            min: 100.0,
            max: 200.0,
        },
        min_clearance: 0.0,
        vehicle: VehicleLimits::paper(),
        weights: Weights::paper(),
        penalty_weight: 1000.0,
        constraint_handling: Default::default(),
        objective: ObjectiveSpec::Spso(SpsoCostParams::default()),
        encoding: EncodingKind::Spherical,
    };
    Scenario::new(spec, Arc::new(t)).unwrap()
}

#[test]
fn each_term_matches_a_hand_computation() {
    let s = flat_scenario();
    // start (11, 11) → (51, 11) → (51, 75) → goal (191, 11), heights 150, 120, 150, 150.
    // The nearest segment, (51, 75)–(191, 11), passes the threat (100, 100)
    // r 20 at d = 6636/153.93 = 43.1 > R + D + S = 31, so J2 = 0.
    let path = [
        [11.0, 11.0, 150.0],
        [51.0, 11.0, 120.0],
        [51.0, 75.0, 150.0],
        [191.0, 11.0, 150.0],
    ];
    let r = evaluate_given_path(&s, &path).expect("valid");
    let seg = [40f64.hypot(30.0), 64f64.hypot(30.0), 140f64.hypot(64.0)];
    assert!((term(&r, "length") - seg.iter().sum::<f64>()).abs() < 1e-9);
    assert_eq!(term(&r, "threats"), 0.0);
    // J3 over the two free waypoints: |120 − 150| + |150 − 150|.
    assert!((term(&r, "altitude") - 30.0).abs() < 1e-9);
    // J4: at (51, 11) a 90° turn (> 45°) counts 90, and the climb angle goes
    // from atan2(−30, 40) = −36.87° to atan2(30, 64) = 25.11°: 61.98° (> 45°).
    // At (51, 75) the turn between (0, 64) and (140, −64) is 114.57° (> 45°),
    // and the climb change 25.11° → 0° stays under 45°.
    let climb1 = (-30f64).atan2(40.0).to_degrees();
    let climb2 = 30f64.atan2(64.0).to_degrees();
    let turn2 = {
        let (ax, ay, bx, by) = (0.0f64, 64.0f64, 140.0f64, -64.0f64);
        (ax * by - ay * bx)
            .abs()
            .atan2(ax * bx + ay * by)
            .to_degrees()
    };
    let j4 = 90.0 + (climb2 - climb1).abs() + turn2;
    assert!((turn2 - 114.57).abs() < 0.01, "{turn2}");
    assert!(
        (term(&r, "smoothness") - j4).abs() < 1e-9,
        "{} vs {j4}",
        term(&r, "smoothness")
    );
    let total = 5.0 * term(&r, "length") + 10.0 * 30.0 + j4;
    assert!((r.breakdown.total - total).abs() < 1e-9);
    assert!(r.feasibility.feasible);

    // Through the danger band: a level segment at y = 100 + 25 passes the
    // threat at d = 25, between R + D = 21 and R + D + S = 31: J2 = 31 − 25.
    let path = [
        [11.0, 11.0, 150.0],
        [11.0, 125.0, 150.0],
        [191.0, 125.0, 150.0],
        [191.0, 11.0, 150.0],
    ];
    let r = evaluate_given_path(&s, &path).expect("valid");
    assert!((term(&r, "threats") - 6.0).abs() < 1e-9);
    // d = 20.5 < R + D = 21: collision, +∞, infeasible.
    let path = [
        [11.0, 11.0, 150.0],
        [11.0, 120.5, 150.0],
        [191.0, 120.5, 150.0],
        [191.0, 11.0, 150.0],
    ];
    let r = evaluate_given_path(&s, &path).expect("valid");
    assert_eq!(term(&r, "threats"), f64::INFINITY);
    assert!(!r.feasibility.feasible);
    // A waypoint below the ground: J3 = +∞.
    let path = [
        [11.0, 11.0, 150.0],
        [51.0, 11.0, -1.0],
        [51.0, 75.0, 150.0],
        [191.0, 11.0, 150.0],
    ];
    let r = evaluate_given_path(&s, &path).expect("valid");
    assert_eq!(term(&r, "altitude"), f64::INFINITY);
}

#[test]
fn spherical_decoding_clamps_to_the_map_and_band() {
    let p = UavProblem::new(Arc::new(christmas())).expect("problem");
    use ridgeline::optim::Problem;
    assert_eq!(p.dimension(), 30);
    // Longest steps, steepest climbs, φ at its upper bound: clamped every time.
    let x: Vec<f64> = (0..10).flat_map(|_| [1.0, 1.0, 1.0]).collect();
    let t = p.scenario().terrain();
    for q in &p.decode(&x)[1..11] {
        assert!((1.0..=1045.0).contains(&q.x) && (1.0..=879.0).contains(&q.y));
        let h = q.z - t.height_nearest(q.x, q.y);
        assert!((100.0 - 1e-9..=200.0 + 1e-9).contains(&h), "{h}");
    }
}

/// The benchmark study in CI size: every algorithm on the real scenario,
/// 2 runs at a reduced budget, finite costs in the benchmark's range and a
/// rank-sum row against SPSO.
#[test]
fn spso_christmas_study_in_ci_size() {
    use ridgeline::optim::{AlgorithmSpec, Budget};
    use ridgeline::planning::{run_study, StudySpec};
    let problem = ridgeline::planning::Planner::new(Arc::new(christmas())).expect("planner");
    let spec = StudySpec {
        algorithms: AlgorithmSpec::NAMES
            .iter()
            .map(|n| AlgorithmSpec::from_name(n).expect("known"))
            .collect(),
        runs: 2,
        seed: 1,
        budget: Budget::new(60, 40),
        initialization: ridgeline::planning::Initialization::Random,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: ridgeline::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let mut report = run_study(&problem, "spso-christmas", &spec).expect("study");
    report.compare_with("spso").expect("reference");
    assert_eq!(report.algorithms.len(), 8);
    for a in &report.algorithms {
        // No path can cost less than ≈ 4,610 (5 × the horizontal distance).
        assert!(a.best > 4_600.0, "{}: {}", a.algorithm, a.best);
        assert!(a.mean.is_finite() || a.feasible_runs < 2, "{}", a.algorithm);
        assert_eq!(a.rank_sum.is_none(), a.algorithm == "spso");
    }
    // The reference swarm finds collision-free paths even at this budget.
    let spso = &report.algorithms[AlgorithmSpec::NAMES
        .iter()
        .position(|n| *n == "spso")
        .unwrap()];
    assert_eq!(spso.feasible_runs, 2);
    assert!(spso.worst < 9_000.0, "{}", spso.worst);
}
