//! The readings of the paper's objective (`{"profile": "paper", "altitude":
//! …, "smoothness_unit": …, "penalty": …}`), each on a path with a known
//! answer, and their parsing.

use crate::objective::{flat, p, scenario, spec};
use crate::support::server::{small_config, start};
use crate::support::{pointers, problem};
use reqwest::StatusCode;
use ridgeline::optim::{AlgorithmSpec, Budget};
use ridgeline::planning::{
    evaluate_path, preset, run_study, AltitudeReading, EvalContext, Initialization, Objective,
    ObjectiveSpec, Obstacle, PaperReading, PenaltyReading, Planner, Point, Scenario, ScenarioSpec,
    SmoothnessUnit, StudySpec, Symmetry,
};
use serde_json::json;
use std::sync::Arc;

fn read(altitude: AltitudeReading, unit: SmoothnessUnit, penalty: PenaltyReading) -> ObjectiveSpec {
    ObjectiveSpec::Paper(PaperReading {
        altitude,
        smoothness_unit: unit,
        penalty,
    })
}

fn with(mut sp: ScenarioSpec, objective: ObjectiveSpec) -> Scenario {
    sp.objective = objective;
    scenario(sp, flat())
}

/// (value, unit, weight, contribution) of one term.
fn term(s: &Scenario, points: &[Point], name: &str) -> (f64, String, f64, f64) {
    let b = Objective::paper(s).breakdown(&EvalContext::new(s, points));
    let t = b
        .terms
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no term {name}"));
    (t.value, t.unit.to_string(), t.weight, t.contribution)
}

use AltitudeReading::{Rms, Std};
use PenaltyReading::{Integrated, Linear, PointWise};
use SmoothnessUnit::{Degrees, Radians};

#[test]
fn altitude_rms_of_the_changes_and_std_of_the_altitudes() {
    // z = 100, 160, 100: changes +60, −60 → RMS 60; altitudes about their
    // mean 120 → deviations −20, 40, −20 → std √((400 + 1600 + 400)/3) = √800.
    let pts = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 160.0),
        p(900.0, 500.0, 100.0),
    ];
    let rms = term(
        &with(spec(vec![]), read(Rms, Radians, Integrated)),
        &pts,
        "altitude_change",
    );
    let std = term(
        &with(spec(vec![]), read(Std, Radians, Integrated)),
        &pts,
        "altitude_change",
    );
    assert!((rms.0 - 60.0).abs() < 1e-12, "{rms:?}");
    assert!((std.0 - 800f64.sqrt()).abs() < 1e-12, "{std:?}");
    assert_eq!((rms.1.as_str(), std.1.as_str()), ("m", "m"));
    // The contribution is w2·H, w2 = 0.3.
    assert!((rms.3 - 0.3 * 60.0).abs() < 1e-12);
    assert!((std.3 - 0.3 * 800f64.sqrt()).abs() < 1e-12);
    // A level path has neither; a monotone climb has both, and they differ.
    let climb = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 130.0),
        p(900.0, 500.0, 160.0),
    ];
    let s = with(spec(vec![]), read(Std, Radians, Integrated));
    // Altitudes 100, 130, 160: std √((900 + 0 + 900)/3) = √600; RMS 30.
    assert!((term(&s, &climb, "altitude_change").0 - 600f64.sqrt()).abs() < 1e-12);
}

#[test]
fn smoothness_in_degrees_is_180_over_pi_times_radians() {
    let pts = [
        p(100.0, 500.0, 100.0),
        p(400.0, 900.0, 100.0),
        p(450.0, 900.0, 220.0),
    ];
    // (300, 400, 0)·(50, 0, 120) = 15000; |a| = 500, |b| = 130.
    let theta = (15000.0f64 / 65000.0).acos();
    let rad = term(
        &with(spec(vec![]), read(Rms, Radians, Integrated)),
        &pts,
        "turning",
    );
    let deg = term(
        &with(spec(vec![]), read(Rms, Degrees, Integrated)),
        &pts,
        "turning",
    );
    assert!((rad.0 - theta).abs() < 1e-12, "{rad:?}");
    assert!((deg.0 - theta.to_degrees()).abs() < 1e-10, "{deg:?}");
    assert!((deg.0 / rad.0 - 180.0 / std::f64::consts::PI).abs() < 1e-12);
    assert_eq!((rad.1.as_str(), deg.1.as_str()), ("rad", "deg"));
    // w3 = 0.2 either way: the contribution scales by 180/π too.
    assert!((deg.3 / rad.3 - 180.0 / std::f64::consts::PI).abs() < 1e-12);
    assert!((deg.3 - 0.2 * theta.to_degrees()).abs() < 1e-10);
}

#[test]
fn point_wise_misses_a_segment_through_an_obstacle_that_integrated_counts() {
    let column = Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 50.0,
        top: None,
    };
    // Every point is 200 m or more from the axis; the middle segment passes
    // through it.
    let pts = [
        p(100.0, 500.0, 100.0),
        p(300.0, 500.0, 100.0),
        p(700.0, 500.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    let obstacles = |penalty| {
        let s = with(spec(vec![column.clone()]), read(Rms, Radians, penalty));
        term(&s, &pts, "obstacles")
    };
    let (point, integrated, linear) = (
        obstacles(PointWise),
        obstacles(Integrated),
        obstacles(Linear),
    );
    assert_eq!(point.0, 0.0);
    assert_eq!(point.3, 0.0);
    // ∫ (r − |x|) dx over the chord = r² = 2500 m².
    assert!(
        (integrated.0 - 2500.0).abs() / 2500.0 < 2e-3,
        "{integrated:?}"
    );
    assert_eq!(integrated.1, "m²");
    // Samples every 10 m from x = 300: at x = 450 … 550, depths 0, 10, …,
    // 50, …, 10 (x = 450 and 550 are on the wall): Σ = 2·(10+20+30+40) + 50.
    assert!((linear.0 - 250.0).abs() < 1e-9, "{linear:?}");
    assert_eq!((point.1.as_str(), linear.1.as_str()), ("m", "m"));
    // Under the point-wise reading that path is "feasible"; the metrics
    // still say it enters the column.
    let s = with(spec(vec![column.clone()]), read(Rms, Radians, PointWise));
    let report = evaluate_path(&s, &Objective::paper(&s), &pts);
    assert!(report.feasibility.feasible, "{:?}", report.feasibility);
    assert!(report.metrics.closest_obstacle_m.expect("an obstacle") < 0.0);
    // A waypoint inside: the paper's max(0, r − d) at that point, 50 − 20.
    let inside = [
        p(100.0, 500.0, 100.0),
        p(500.0, 520.0, 100.0),
        p(900.0, 500.0, 100.0),
    ];
    assert!((term(&s, &inside, "obstacles").0 - 30.0).abs() < 1e-12);
}

#[test]
fn linear_sums_the_violation_at_points_every_sample_step() {
    // Flat ground at 20 m, clearance 10 m (so z < 30 m is short), cells and
    // sample step 10 m. The middle segment is 5 m short over 400 m.
    let mut sp = spec(vec![]);
    sp.altitude = ridgeline::planning::AltitudeLimits::absolute(0.0, 450.0);
    let pts = [
        p(100.0, 500.0, 100.0),
        p(300.0, 500.0, 25.0),
        p(700.0, 500.0, 25.0),
        p(900.0, 500.0, 100.0),
    ];
    let clearance = |penalty| {
        let s = with(sp.clone(), read(Rms, Radians, penalty));
        term(&s, &pts, "terrain_clearance").0
    };
    // Point-wise: the two low waypoints, 5 m each.
    assert!((clearance(PointWise) - 10.0).abs() < 1e-12);
    // Linear: the ramps are 213.6 m, K = 22 samples at z = 100 − 75k/22
    // (down) and 25 + 75k/22 (up); the middle segment has K = 40 samples at
    // 25 m. Short: the down ramp's k = 21 (75·21/22 − 70), the 40 middle
    // samples (5 each), the up ramp's k = 0 (5, the waypoint) and k = 1.
    let ramp: f64 = 75.0 * 21.0 / 22.0 - 70.0;
    let expected = ramp + 40.0 * 5.0 + 5.0 + (5.0 - 75.0 / 22.0);
    assert!((ramp - (5.0 - 75.0 / 22.0)).abs() < 1e-12);
    assert!(
        (clearance(Linear) - expected).abs() < 1e-9,
        "{} vs {expected}",
        clearance(Linear)
    );
    // Integrated: the exact m² of the existing test (2000 + ramps).
    assert!(clearance(Integrated) > 2000.0);
    // A waypoint 10 m above the 450 m ceiling (the band reads the same way).
    let high = [
        p(100.0, 500.0, 100.0),
        p(500.0, 500.0, 460.0),
        p(900.0, 500.0, 100.0),
    ];
    let s = with(spec(vec![]), read(Rms, Radians, PointWise));
    assert!((term(&s, &high, "altitude_limits").0 - 10.0).abs() < 1e-12);
}

#[test]
fn the_default_reading_reads_and_writes_as_before() {
    let before = json!({"profile": "paper"});
    let objective: ObjectiveSpec = serde_json::from_value(before.clone()).expect("parses");
    assert_eq!(objective, ObjectiveSpec::default());
    assert_eq!(serde_json::to_value(&objective).expect("json"), before);
    // The default written out is the same reading, and written back short.
    let explicit = json!({"profile": "paper", "altitude": "rms", "smoothness_unit": "radians", "penalty": "integrated"});
    let objective: ObjectiveSpec = serde_json::from_value(explicit).expect("parses");
    assert_eq!(objective, ObjectiveSpec::default());
    assert_eq!(serde_json::to_value(&objective).expect("json"), before);
    // Another reading keeps only what differs.
    let degrees =
        json!({"profile": "paper", "smoothness_unit": "degrees", "penalty": "point_wise"});
    let objective: ObjectiveSpec = serde_json::from_value(degrees.clone()).expect("parses");
    assert_eq!(objective, read(Rms, Degrees, PointWise));
    assert_eq!(serde_json::to_value(&objective).expect("json"), degrees);
    // A default breakdown has no `reading`; another names it.
    let s = with(spec(vec![]), ObjectiveSpec::default());
    let pts = [s.start(), p(500.0, 600.0, 120.0), s.goal()];
    let b = serde_json::to_value(Objective::paper(&s).breakdown(&EvalContext::new(&s, &pts)))
        .expect("json");
    assert!(b.get("reading").is_none(), "{b}");
    let s = with(spec(vec![]), read(Std, Degrees, Linear));
    let b = Objective::paper(&s).breakdown(&EvalContext::new(&s, &pts));
    assert_eq!(
        serde_json::to_value(&b).expect("json")["reading"],
        json!({"altitude": "std", "smoothness_unit": "degrees", "penalty": "linear"})
    );
    assert_eq!(
        b.paper_reading(),
        Some(PaperReading {
            altitude: Std,
            smoothness_unit: Degrees,
            penalty: Linear
        })
    );
}

#[test]
fn a_bad_reading_is_refused_with_its_field_named() {
    let mut base =
        serde_json::to_value(preset("paper-s1").expect("preset").scenario).expect("json");
    for (field, value) in [
        ("altitude", json!("mean")),
        ("smoothness_unit", json!("gradians")),
        ("penalty", json!("pointwise")),
        ("penalty", json!(1)),
    ] {
        base["objective"] = json!({"profile": "paper", field: value});
        let e = serde_json::from_value::<ScenarioSpec>(base.clone()).expect_err("refused");
        assert!(
            e.to_string().starts_with(&format!("{field}: ")),
            "{field}: {e}"
        );
    }
    base["objective"] = json!({"profile": "paper", "smoothness": "degrees"});
    let e = serde_json::from_value::<ScenarioSpec>(base).expect_err("refused");
    assert!(e.to_string().contains("unknown field `smoothness`"), "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_api_answers_a_bad_reading_with_422_naming_it() {
    let s = start(small_config()).await;
    let mut scenario =
        serde_json::to_value(preset("paper-s1").expect("preset").scenario).expect("json");
    scenario["objective"] = json!({"profile": "paper", "penalty": "somewhere"});
    let r = s
        .post_json("/v1/jobs", &json!({"scenario": scenario}))
        .await;
    let body = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario/objective"], "{body}");
    let message = body["errors"][0]["message"].as_str().unwrap_or_default();
    assert!(
        message.starts_with("penalty: unknown variant `somewhere`"),
        "{body}"
    );
    assert!(message.contains("point_wise"), "{body}");
}

#[test]
fn a_study_reports_each_terms_mean_contribution() {
    let mut sp = preset("paper-s1").expect("preset").scenario;
    sp.objective = read(Rms, Degrees, Integrated);
    let s = Scenario::new(sp, Arc::new(ridgeline::terrain::paper())).expect("scenario");
    let planner = Planner::new(Arc::new(s)).expect("planner");
    let study = StudySpec {
        algorithms: vec![AlgorithmSpec::default()],
        runs: 2,
        seed: 3,
        budget: Budget::new(10, 5),
        initialization: Initialization::Guided,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        polish: false,
        symmetries: vec![Symmetry::Identity],
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let report = run_study(&planner, "paper-s1", &study).expect("study");
    let row = &report.algorithms[0];
    let names: Vec<&str> = row.mean_contributions.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "altitude_change",
            "altitude_limits",
            "climb_angle",
            "length",
            "obstacles",
            "terrain_clearance",
            "turn_speed",
            "turning"
        ]
    );
    // Static penalty (the preset's): the contributions add up to the cost.
    let sum: f64 = row.mean_contributions.values().sum();
    assert!(
        (sum - row.mean).abs() < 1e-9 * row.mean,
        "{sum} vs {}",
        row.mean
    );
    // In degrees S is a visible share of f (in radians it is under 1 %).
    let turning = row.mean_contributions["turning"];
    assert!(turning > 0.01 * row.mean, "{turning} of {}", row.mean);
    // A row stored before the field reads back with none.
    let mut json = serde_json::to_value(row).expect("json");
    json.as_object_mut()
        .expect("object")
        .remove("mean_contributions");
    let old: ridgeline::planning::StudyReport = serde_json::from_value(json!({
        "scenario": "s", "runs": 2, "seed": 3, "population": 10, "iterations": 5,
        "algorithms": [json],
    }))
    .expect("reads");
    assert!(old.algorithms[0].mean_contributions.is_empty());
}
