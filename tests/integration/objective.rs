//! The paper's objective term by term, on terrains and paths with known answers.

use ridgeline::planning::{
    evaluate_path, AltitudeLimits, AltitudeReference, EvalContext, Objective, Obstacle, Point,
    Scenario, ScenarioSpec, VehicleLimits, Weights,
};
use ridgeline::terrain::{self, Terrain};
use std::sync::Arc;

/// 1000 × 1000 m of flat ground at 20 m, 10 m cells.
pub(crate) fn flat() -> Arc<Terrain> {
    Arc::new(terrain::flat(101, 101, 10.0, 20.0).unwrap())
}

pub(crate) fn spec(obstacles: Vec<Obstacle>) -> ScenarioSpec {
    ScenarioSpec {
        terrain: "test".into(),
        start: [100.0, 500.0, 100.0],
        goal: [900.0, 500.0, 100.0],
        waypoints: 1.into(),
        obstacles,
        altitude: AltitudeLimits::absolute(50.0, 450.0),
        min_clearance: 10.0,
        vehicle: VehicleLimits::paper(),
        weights: Weights::paper(),
        penalty_weight: 1000.0,
        constraint_handling: Default::default(),
        objective: Default::default(),
        encoding: Default::default(),
    }
}

pub(crate) fn scenario(spec: ScenarioSpec, terrain: Arc<Terrain>) -> Scenario {
    Scenario::new(spec, terrain).expect("valid test scenario")
}

fn term(s: &Scenario, points: &[Point], name: &str) -> f64 {
    let b = Objective::paper(s).breakdown(&EvalContext::new(s, points));
    b.terms
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no term {name}"))
        .value
}

pub(crate) fn p(x: f64, y: f64, z: f64) -> Point {
    Point::new(x, y, z)
}

#[test]
fn length_altitude_change_and_turning_of_a_known_polyline() {
    let s = scenario(spec(vec![]), flat());
    // 3-4-5 triangle leg then a vertical-ish climb: 500 + 130.
    let pts = [
        p(100.0, 500.0, 100.0),
        p(400.0, 900.0, 100.0),
        p(450.0, 900.0, 220.0),
    ];
    assert!((term(&s, &pts, "length") - 630.0).abs() < 1e-9);
    // Δz = 0, 120: RMS = √(120²/2).
    assert!((term(&s, &pts, "altitude_change") - (7200f64).sqrt()).abs() < 1e-9);
    // (300, 400, 0)·(50, 0, 120) = 15000; |a| = 500, |b| = 130 → cos = 15000/65000.
    let expected = (15000.0f64 / 65000.0).acos();
    assert!((term(&s, &pts, "turning") - expected).abs() < 1e-12);
    // Straight line: no turning at all, even through a repeated point.
    let straight = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 100.0),
        p(500.0, 500.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    assert_eq!(term(&s, &straight, "turning"), 0.0);
}

#[test]
fn weighted_sum_matches_the_terms() {
    let s = scenario(spec(vec![]), flat());
    let pts = [
        p(100.0, 500.0, 100.0),
        p(500.0, 700.0, 150.0),
        p(900.0, 500.0, 100.0),
    ];
    let b = Objective::paper(&s).breakdown(&EvalContext::new(&s, &pts));
    let l = term(&s, &pts, "length");
    let h = term(&s, &pts, "altitude_change");
    let t = term(&s, &pts, "turning");
    assert!((b.cost - (0.5 * l + 0.3 * h + 0.2 * t)).abs() < 1e-9);
    assert_eq!(b.penalty, 0.0);
    assert_eq!(b.total, b.cost);
}

#[test]
fn clear_path_has_zero_penalties_and_is_feasible() {
    let s = scenario(
        spec(vec![Obstacle::Cylinder {
            center: [500.0, 300.0],
            radius: 50.0,
            top: None,
        }]),
        flat(),
    );
    let pts = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    let report = evaluate_path(&s, &Objective::paper(&s), &pts);
    assert!(report.feasibility.feasible, "{:?}", report.feasibility);
    assert_eq!(report.breakdown.penalty, 0.0);
    // Closest approach: 200 m from the axis minus the 50 m radius.
    assert!((report.metrics.closest_obstacle_m.unwrap() - 150.0).abs() < 1e-9);
    assert!((report.metrics.min_terrain_clearance_m - 80.0).abs() < 1e-9);
}

#[test]
fn obstacle_penalty_grows_with_intrusion() {
    let column = Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 50.0,
        top: None,
    };
    let s = scenario(spec(vec![column]), flat());
    let through = |offset: f64| {
        let pts = [
            p(100.0, 500.0 + offset, 100.0),
            p(900.0, 500.0 + offset, 100.0),
        ];
        term(&s, &pts, "obstacles")
    };
    assert_eq!(through(60.0), 0.0);
    assert_eq!(through(50.0), 0.0);
    let (grazing, half, centre) = (through(45.0), through(25.0), through(0.0));
    assert!(
        0.0 < grazing && grazing < half && half < centre,
        "{grazing} {half} {centre}"
    );
    // Through the centre, ∫ (r − |x|) dx over the chord = r² = 2500 m².
    assert!((centre - 2500.0).abs() / 2500.0 < 2e-3, "{centre}");
}

#[test]
fn terrain_clearance_sums_the_shortfall_over_grid_pieces() {
    // Ground at 20 m, clearance 10 m: a segment at 25 m over x 300..700 is
    // 5 m short along 400 m → 2000 m² (plus the ramps either side).
    let mut sp = spec(vec![]);
    sp.altitude = AltitudeLimits::absolute(0.0, 450.0);
    let s = scenario(sp, flat());
    let pts = [
        p(100.0, 500.0, 100.0),
        p(300.0, 500.0, 25.0),
        p(700.0, 500.0, 25.0),
        p(900.0, 500.0, 100.0),
    ];
    let v = term(&s, &pts, "terrain_clearance");
    // The measure is the upper sum over the pieces between grid lines (10 m
    // of x here): each ramp falls 100 → 25 m in 20 pieces of 213.6/20 m,
    // and its last two pieces end 1.25 m and 5 m short.
    let expected = 2000.0 + 2.0 * (1.25 + 5.0) * (200f64.hypot(75.0) / 20.0);
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
    let report = evaluate_path(&s, &Objective::paper(&s), &pts);
    assert!(!report.feasibility.feasible);
    assert_eq!(
        report.feasibility.violations[0].constraint,
        "terrain_clearance"
    );
    assert!((report.metrics.min_terrain_clearance_m - 5.0).abs() < 1e-9);
}

#[test]
fn absolute_and_above_ground_altitude_limits() {
    let s = scenario(spec(vec![]), flat());
    // 400 m at 460 m: 10 m above the 450 m ceiling, plus two ramps.
    let pts = [
        p(100.0, 500.0, 100.0),
        p(300.0, 500.0, 460.0),
        p(700.0, 500.0, 460.0),
        p(900.0, 500.0, 100.0),
    ];
    let v = term(&s, &pts, "altitude_limits");
    // Absolute limits are integrated exactly: each ramp exceeds 450 m over
    // its last 10/360 of 411.8 m, by up to 10 m.
    let expected = 4000.0 + 2.0 * 0.5 * 10.0 * (200f64.hypot(360.0) * 10.0 / 360.0);
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");

    // A slope z = 0.1·x with a 120 m AGL ceiling: climbing to 200 m at once
    // is 185 m above the ground at x = 150; following the slope is not.
    let slope = Arc::new(terrain::plane(101, 101, 10.0, (0.0, 0.0), 0.0, 0.1, 0.0).unwrap());
    let mut sp = spec(vec![]);
    sp.altitude = AltitudeLimits {
        reference: AltitudeReference::AboveGround,
        min: 20.0,
        max: 120.0,
    };
    sp.start = [100.0, 500.0, 100.0];
    sp.goal = [900.0, 500.0, 200.0];
    let s = scenario(sp, slope);
    let level = [
        p(100.0, 500.0, 100.0),
        p(150.0, 500.0, 200.0),
        p(900.0, 500.0, 200.0),
    ];
    assert!(term(&s, &level, "altitude_limits") > 0.0);
    let following = [
        p(100.0, 500.0, 100.0),
        p(800.0, 500.0, 180.0),
        p(900.0, 500.0, 200.0),
    ];
    assert_eq!(term(&s, &following, "altitude_limits"), 0.0);
}

#[test]
fn invalid_scenarios_name_the_field() {
    let bad = |f: &dyn Fn(&mut ScenarioSpec)| {
        let mut sp = spec(vec![Obstacle::Sphere {
            center: [500.0, 500.0, 300.0],
            radius: 20.0,
        }]);
        f(&mut sp);
        Scenario::new(sp, flat())
            .expect_err("must be rejected")
            .errors
    };
    let first = |f: &dyn Fn(&mut ScenarioSpec)| bad(f)[0].pointer.clone();
    assert_eq!(first(&|s| s.start[0] = f64::NAN), "/start/0");
    assert_eq!(first(&|s| s.goal = [1500.0, 500.0, 100.0]), "/goal");
    assert_eq!(first(&|s| s.start[2] = 25.0), "/start/2");
    assert_eq!(first(&|s| s.waypoints = 0.into()), "/waypoints");
    assert_eq!(first(&|s| s.waypoints = 65.into()), "/waypoints");
    assert_eq!(
        first(&|s| s.obstacles[0] = Obstacle::Sphere {
            center: [0.0; 3],
            radius: -1.0
        }),
        "/obstacles/0/radius"
    );
    assert_eq!(first(&|s| s.altitude.max = f64::INFINITY), "/altitude/max");
    assert_eq!(first(&|s| s.altitude.min = 500.0), "/altitude/max");
    assert_eq!(first(&|s| s.vehicle.speed_min = -1.0), "/vehicle/speed_min");
    assert_eq!(first(&|s| s.penalty_weight = 0.0), "/penalty_weight");
    assert_eq!(first(&|s| s.goal = s.start), "/goal");
    assert_eq!(
        first(&|s| s.obstacles[0] = Obstacle::Sphere {
            center: [100.0, 500.0, 100.0],
            radius: 5.0
        }),
        "/start"
    );
    // Finite but out of range: named with the range, so no cost, measure
    // or picture can overflow to infinity.
    let named = |f: &dyn Fn(&mut ScenarioSpec)| {
        let e = bad(f);
        (e[0].pointer.clone(), e[0].message.clone())
    };
    for (f, pointer, range) in [
        (
            &(|s: &mut ScenarioSpec| s.altitude.max = 1e300) as &dyn Fn(&mut ScenarioSpec),
            "/altitude/max",
            "between -100000 and 100000 m",
        ),
        (
            &|s: &mut ScenarioSpec| s.weights.length = 1e300,
            "/weights/length",
            "at most 1000000",
        ),
        (
            &|s: &mut ScenarioSpec| s.vehicle.speed_max = 1e9,
            "/vehicle/speed_max",
            "at most 1000 m/s",
        ),
        (
            &|s: &mut ScenarioSpec| s.min_clearance = 2e4,
            "/min_clearance",
            "at most 10000 m",
        ),
        (
            &|s: &mut ScenarioSpec| s.penalty_weight = 1e300,
            "/penalty_weight",
            "at most 1000000000000",
        ),
        (
            &|s: &mut ScenarioSpec| {
                s.obstacles[0] = Obstacle::Sphere {
                    center: [500.0, 500.0, 300.0],
                    radius: 1e300,
                }
            },
            "/obstacles/0/radius",
            "at most 1000000 m",
        ),
    ] {
        let (p, message) = named(f);
        assert_eq!(p, pointer);
        assert!(message.contains(range), "{pointer}: {message}");
    }
    // Several problems are all reported.
    assert_eq!(
        bad(&|s| {
            s.waypoints = 0.into();
            s.min_clearance = -1.0
        })
        .len(),
        2
    );
}

#[test]
fn feasibility_rules_rank_every_feasible_path_before_every_infeasible_one() {
    use ridgeline::planning::ConstraintHandling;
    let column = Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 50.0,
        top: None,
    };
    let mut with_rules = spec(vec![column.clone()]);
    with_rules.constraint_handling = ConstraintHandling::FeasibilityRules;
    let rules = scenario(with_rules.clone(), flat());
    let mut with_penalty = with_rules;
    with_penalty.constraint_handling = ConstraintHandling::StaticPenalty;
    let penalty = scenario(with_penalty, flat());
    // Straight through the column (short) and a long zig-zag around it.
    let through = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    let detour = [
        p(100.0, 500.0, 100.0),
        p(500.0, 990.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    let total = |s: &Scenario, pts: &[Point]| evaluate_path(s, &Objective::paper(s), pts);
    let (bad, good) = (total(&rules, &through), total(&rules, &detour));
    assert!(good.feasibility.feasible && !bad.feasibility.feasible);
    // Feasible: the cost alone.
    assert_eq!(good.breakdown.total, good.breakdown.cost);
    // Infeasible: the offset (here 10^5, the power of ten above 0.5·65·1469.7
    // + 0.3·400 + 0.2·65·π = 47,926) plus the violation, whatever the cost.
    assert_eq!(bad.breakdown.infeasible_offset, Some(1e5));
    let measure = term(&rules, &through, "obstacles");
    assert_eq!(bad.breakdown.penalty, measure);
    assert_eq!(bad.breakdown.total, 1e5 + measure);
    assert!(bad.breakdown.total > good.breakdown.total);
    // The same two paths under the static penalty: a deep enough shortcut
    // is cheap (λ(1 + v) for v in m²), a shallow one still loses.
    let (bad, good) = (total(&penalty, &through), total(&penalty, &detour));
    assert_eq!(
        bad.breakdown.total,
        bad.breakdown.cost + 1000.0 * (1.0 + measure)
    );
    assert_eq!(good.breakdown.total, good.breakdown.cost);
    assert_eq!(bad.breakdown.infeasible_offset, None);
}
