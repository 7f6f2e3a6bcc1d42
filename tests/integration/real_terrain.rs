//! Feasible plans on real terrain: the real-terrain suite, the Jacksboro
//! request of issue 10, `"waypoints": "auto"`, and requests that are
//! infeasible on their face.

use crate::support::server::{small_config, start};
use crate::support::{pointers, problem};
use reqwest::StatusCode;
use ridgeline::optim::{AlgorithmSpec, Budget, NoObserver};
use ridgeline::planning::real_terrain::SUITE;
use ridgeline::planning::{plan, preset, PlanSettings};
use ridgeline::planning::{Planner, Scenario};
use serde_json::{json, Value};
use std::process::Command;
use std::sync::Arc;

fn planner(name: &str) -> Planner {
    let scenario = preset(name)
        .and_then(|p| p.build())
        .expect("suite preset (DEMs in ../shared/data)");
    Planner::new(Arc::new(scenario)).expect("planner")
}

/// Every algorithm, two seeded runs on every case at the default budget:
/// feasible, and never worse than the guided seed (the seed is in the
/// population, elitism keeps it, polishing never raises the cost).
#[test]
fn every_algorithm_plans_feasibly_on_every_case_and_never_worse_than_its_seed() {
    for case in SUITE {
        let planner = planner(case);
        let guided = planner.guided().expect("a guided route");
        assert!(guided.report.feasibility.feasible, "{case}: guided path");
        let seed_cost = guided.report.breakdown.total;
        for name in AlgorithmSpec::NAMES {
            let algorithm = AlgorithmSpec::from_name(name).expect("algorithm");
            for seed in [1, 2] {
                let settings = PlanSettings::job(algorithm.clone(), Budget::new(50, 200), seed);
                let r = plan(&planner, &settings, &mut NoObserver).expect("plan");
                assert!(r.report.feasibility.feasible, "{case} {name} {seed}");
                let g = r.guided.expect("guided stage");
                assert_eq!(g.cost, seed_cost);
                let polished = r.polished.expect("polished stage");
                assert!(r.optimized.cost <= g.cost, "{case} {name}: {r:?}");
                assert!(polished.cost <= r.optimized.cost, "{case} {name}");
                assert_eq!(r.report.breakdown.total, polished.cost);
                assert!(r.hints.is_empty());
            }
        }
    }
}

/// Issue 10's request, as a scenario file with above-ground point
/// altitudes, through the binary: NQSMA, GWO and CMA-ES plan it feasibly.
#[test]
fn the_jacksboro_request_of_issue_10_is_feasible_with_nqsma_gwo_and_cmaes() {
    let dir = crate::support::process::TempDir::new("jacksboro-agl");
    let file = dir.path().join("jacksboro-agl.json");
    let scenario = json!({
        "terrain": "../shared/data/jacksboro_fault_dem_utm16n_90m.asc",
        "point_altitudes": "agl",
        "start": [744027, 4051022, 75], "goal": [748721, 4054760, 75],
        "waypoints": 24,
        "obstacles": [
            {"type": "cylinder", "center": [745905, 4052517], "radius": 360},
            {"type": "cylinder", "center": [747078, 4053452], "radius": 360}
        ],
        "altitude": {"reference": "above_ground", "min": 30, "max": 120},
        "min_clearance": 20,
        "vehicle": {"speed_min": 5, "speed_max": 20, "accel_min": -3, "accel_max": 3}
    });
    std::fs::write(&file, scenario.to_string()).expect("write");
    for algorithm in ["nqsma", "gwo", "cmaes"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
            .args(["plan", "--scenario-file"])
            .arg(&file)
            .args(["--algorithm", algorithm, "--format", "json"])
            .output()
            .expect("binary runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r: Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_eq!(
            r["feasibility"]["feasible"], true,
            "{algorithm}: {}",
            r["feasibility"]
        );
        assert_eq!(r["initialization"], "guided");
        assert_eq!(r["waypoints"], 24);
        // The ends stay 75 m above the ground the file gives them.
        assert_eq!(r["path"].as_array().map(Vec::len), Some(26));
    }
    // With the paper's random start it is not feasible, and says what to do.
    let out = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args(["plan", "--scenario-file"])
        .arg(&file)
        .args(["--initialization", "random", "--format", "json"])
        .output()
        .expect("binary runs");
    let r: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["feasibility"]["feasible"], false);
    let hints = r["hints"].as_array().expect("hints");
    assert!(
        hints
            .iter()
            .any(|h| h.as_str().unwrap_or("").contains("guided")),
        "{hints:?}"
    );
    let worst = &r["feasibility"]["violations"][0]["worst"];
    assert!(worst["amount"].as_f64().unwrap_or(0.0) > 0.0, "{worst}");
    assert_eq!(worst["at"].as_array().map(Vec::len), Some(3));
}

#[test]
fn auto_waypoints_follow_the_terrain_and_are_reported() {
    let mut p = preset("real-christmas-agl").expect("preset");
    p.scenario.waypoints = ridgeline::planning::WaypointCount::Auto;
    let terrain = Arc::new(ridgeline::terrain::builtin("christmas").expect("terrain"));
    let auto = Planner::new(Arc::new(Scenario::new(p.scenario, terrain).expect("valid")))
        .expect("planner");
    let n = auto.scenario().waypoints();
    let needed = auto.route().needed_waypoints().expect("a clear route");
    assert!(n >= needed && n <= 64, "{n} (needs {needed})");
    let settings = PlanSettings::job(AlgorithmSpec::default(), Budget::new(30, 40), 1);
    let r = plan(&auto, &settings, &mut NoObserver).expect("plan");
    assert_eq!(r.waypoints, n);
    assert!(r.report.feasibility.feasible);
    // The same request chooses the same count (a restart rebuilds it).
    assert_eq!(planner_auto_again(), n);
}

fn planner_auto_again() -> usize {
    let mut p = preset("real-christmas-agl").expect("preset");
    p.scenario.waypoints = ridgeline::planning::WaypointCount::Auto;
    let terrain = Arc::new(ridgeline::terrain::builtin("christmas").expect("terrain"));
    Planner::new(Arc::new(Scenario::new(p.scenario, terrain).expect("valid")))
        .expect("planner")
        .scenario()
        .waypoints()
}

/// A scenario on the built-in paper terrain, as JSON.
fn paper_scenario(extra: Value) -> Value {
    let mut s = json!({
        "terrain": "builtin:paper",
        "start": [100, 500, 100], "goal": [500, 100, 300],
        "altitude": {"reference": "absolute", "min": 50, "max": 450}
    });
    if let (Some(s), Some(extra)) = (s.as_object_mut(), extra.as_object()) {
        s.extend(extra.clone());
    }
    s
}

#[tokio::test]
async fn requests_infeasible_on_their_face_and_bad_new_fields_are_422() {
    let s = start(small_config()).await;
    // A ring of columns around the goal, a wall at least 50 m thick (the
    // check is a proof over grid squares, so it sees walls a few squares
    // thick): no route reaches the goal.
    let ring: Vec<Value> = (0..12)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 12.0;
            json!({"type": "cylinder", "center": [500.0 + 60.0 * a.cos(), 100.0 + 60.0 * a.sin()], "radius": 30})
        })
        .collect();
    let body = json!({"scenario": paper_scenario(json!({"obstacles": ring}))});
    let p = problem(
        s.post_json("/v1/jobs", &body).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(pointers(&p), ["/scenario/goal"]);
    assert!(
        p["detail"]
            .as_str()
            .unwrap_or("")
            .contains("cannot be reached"),
        "{p}"
    );
    // The same for a study.
    let p = problem(
        s.post_json("/v1/studies", &body).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(pointers(&p), ["/scenario/goal"]);
    // Each new field is named when wrong.
    for (body, pointer) in [
        (
            json!({"scenario": "paper-s1", "initialization": "sideways"}),
            "/initialization",
        ),
        (json!({"scenario": "paper-s1", "polish": "yes"}), "/polish"),
        (
            json!({"scenario": paper_scenario(json!({"waypoints": "many"}))}),
            "/scenario/waypoints",
        ),
        (
            json!({"scenario": paper_scenario(json!({"waypoints": 0}))}),
            "/scenario/waypoints",
        ),
        (
            json!({"scenario": paper_scenario(json!({"waypoints": 65}))}),
            "/scenario/waypoints",
        ),
        (
            json!({"scenario": paper_scenario(json!({"constraint_handling": "deb"}))}),
            "/scenario/constraint_handling",
        ),
    ] {
        let p = problem(
            s.post_json("/v1/jobs", &body).await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(pointers(&p), [pointer], "{body}: {p}");
    }
}

#[tokio::test]
async fn a_job_reports_its_pipeline_stages_over_http() {
    let s = start(small_config()).await;
    let job = s
        .run_job(&json!({
            "scenario": paper_scenario(json!({"waypoints": "auto"})),
            "population": 20, "iterations": 20, "seed": 4
        }))
        .await;
    let r = &job["result"];
    assert_eq!(r["initialization"], "guided");
    assert_eq!(job["initialization"], "guided");
    assert_eq!(job["polish"], true);
    let n = r["waypoints"].as_u64().expect("waypoints used");
    assert!((2..=64).contains(&n), "{n}");
    assert!(r["guided"]["cost"].as_f64() >= r["optimized"]["cost"].as_f64());
    assert!(r["optimized"]["cost"].as_f64() >= r["polished"]["cost"].as_f64());
    assert_eq!(r["feasibility"]["feasible"], true);
    // A study leaves polishing off unless asked.
    let study = s
        .accepted(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 2,
                    "population": 10, "iterations": 5, "initialization": "random"}),
        )
        .await;
    assert_eq!(study["polish"], false);
    assert_eq!(study["initialization"], "random");
}
