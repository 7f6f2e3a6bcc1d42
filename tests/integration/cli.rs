//! The `ridgeline` binary, run as a user would.

use crate::support::violated;
use std::process::Command;

fn ridgeline(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn stdout(args: &[&str]) -> String {
    let out = ridgeline(args);
    assert!(
        out.status.success(),
        "ridgeline {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn study_json_has_every_algorithm_and_repeats_exactly() {
    let args = [
        "study",
        "--scenario",
        "paper-s1",
        "--runs",
        "3",
        "--seed",
        "1",
        "--iterations",
        "30",
        "--format",
        "json",
        "--no-timings",
    ];
    let first = stdout(&args);
    assert_eq!(
        first,
        stdout(&args),
        "two identical studies printed different output"
    );
    let v: serde_json::Value = serde_json::from_str(&first).expect("one JSON object");
    assert_eq!(v["scenario"], "paper-s1");
    assert_eq!(v["runs"], 3);
    let names: Vec<_> = v["algorithms"]
        .as_array()
        .expect("algorithms")
        .iter()
        .map(|a| a["algorithm"].as_str().expect("name").to_string())
        .collect();
    assert_eq!(names, ["nqsma", "mtbo", "dbo", "gwo", "woa"]);
    for a in v["algorithms"].as_array().expect("algorithms") {
        for key in [
            "feasible_runs",
            "best",
            "mean",
            "std",
            "worst",
            "mean_evaluations",
        ] {
            assert!(a[key].is_number(), "{key} missing in {a}");
        }
        // Equal evaluations by default: what 30 iterations of 50 nominally buy.
        assert!(
            a["mean_evaluations"].as_f64().expect("evaluations") <= 1550.0,
            "{a}"
        );
        assert!(a.get("mean_seconds").is_none());
    }
    assert_eq!(v["max_evaluations"], 1550);
    // The paper's iteration budget on request: 30 iterations each, whatever
    // they cost.
    let mut paper = args.to_vec();
    paper.extend(["--budget", "iterations", "--algorithms", "lshade,gwo"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&paper)).expect("one JSON object");
    assert!(v.get("max_evaluations").is_none(), "{v}");
    let evaluations: Vec<f64> = v["algorithms"]
        .as_array()
        .expect("algorithms")
        .iter()
        .map(|a| {
            assert_eq!(a["mean_convergence"].as_array().expect("curve").len(), 31);
            a["mean_evaluations"].as_f64().expect("evaluations")
        })
        .collect();
    // L-SHADE's population shrinks, so its 30 iterations cost less.
    assert!(
        evaluations[0] < 0.7 * evaluations[1],
        "L-SHADE spends less per iteration: {evaluations:?}"
    );
}

#[test]
fn study_at_two_budgets_on_generated_instances_ranks_the_algorithms() {
    let args = [
        "study",
        "--scenario",
        "paper-s1",
        "--algorithms",
        "gwo,woa",
        "--runs",
        "2",
        "--population",
        "10",
        "--budgets",
        "400,200",
        "--instances",
        "3",
        "--instance-seed",
        "9",
        "--format",
        "json",
        "--no-timings",
    ];
    let v: serde_json::Value = serde_json::from_str(&stdout(&args)).expect("one JSON object");
    let tables = v["tables"].as_array().expect("tables");
    let cells: Vec<(u64, u64)> = tables
        .iter()
        .map(|t| {
            (
                t["instance"].as_u64().unwrap(),
                t["max_evaluations"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        cells,
        [(0, 200), (0, 400), (1, 200), (1, 400), (2, 200), (2, 400)]
    );
    let rankings = v["rankings"].as_array().expect("rankings");
    assert_eq!(rankings.len(), 2);
    for (k, e) in rankings.iter().zip([200, 400]) {
        assert_eq!(
            (k["max_evaluations"].as_u64(), k["instances"].as_u64()),
            (Some(e), Some(3))
        );
        let names: Vec<&str> = k["standings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["algorithm"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["gwo", "woa"]);
    }
    let text = stdout(&args[..args.len() - 3]);
    assert!(
        text.contains("over 3 instances, 200 evaluations each"),
        "{text}"
    );
    assert!(
        text.contains("| algorithm | mean rank | wins | win rate | feasible runs |"),
        "{text}"
    );
    // Asking for more than the bound names the flag.
    let out = ridgeline(&["study", "--scenario", "paper-s1", "--instances", "0"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--instances: must be between 1 and 100, got 0"),
        "{err}"
    );
}

#[test]
fn study_plans_in_the_frames_asked_for() {
    let args = |symmetries: &str| {
        let out = stdout(&[
            "study",
            "--scenario",
            "paper-s1",
            "--algorithms",
            "gwo",
            "--runs",
            "8",
            "--iterations",
            "5",
            "--population",
            "10",
            "--format",
            "json",
            "--no-timings",
            "--symmetries",
            symmetries,
        ]);
        serde_json::from_str::<serde_json::Value>(&out).expect("JSON")
    };
    let framed = args("mirror_x, transpose");
    assert_eq!(
        framed["symmetries"],
        serde_json::json!(["mirror_x", "transpose"])
    );
    assert_eq!(
        args("identity")["symmetries"],
        serde_json::json!(["identity"])
    );
    assert_eq!(args("all")["symmetries"].as_array().map(Vec::len), Some(8));
}

#[test]
fn plan_prints_path_breakdown_and_metrics() {
    let out = stdout(&[
        "plan",
        "--scenario",
        "paper-s1",
        "--algorithm",
        "gwo",
        "--seed",
        "7",
        "--iterations",
        "20",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["path"].as_array().expect("path").len(), 12);
    assert_eq!(v["path"][0], serde_json::json!([100.0, 500.0, 100.0]));
    assert!(v["breakdown"]["total"].is_number());
    assert!(v["metrics"]["flight_time_s"].as_f64().expect("time") > 0.0);
    assert!(v["feasibility"]["feasible"].is_boolean());
    assert_eq!(v["convergence"].as_array().expect("curve").len(), 21);
    let text = stdout(&["plan", "--scenario", "paper-s2", "--iterations", "5"]);
    assert!(
        text.contains("cost breakdown") && text.contains("flight time"),
        "{text}"
    );
}

#[test]
fn bad_input_fails_with_a_message_not_a_panic() {
    for (args, needle) in [
        (vec!["plan", "--scenario", "nowhere"], "unknown scenario"),
        (
            vec!["plan", "--scenario", "paper-s1", "--algorithm", "sa"],
            "algorithm",
        ),
        (
            vec![
                "plan",
                "--scenario",
                "paper-s1",
                "--params",
                "{\"alpha\": 7}",
            ],
            "alpha",
        ),
        (
            vec!["plan", "--scenario", "paper-s1", "--population", "0"],
            "population",
        ),
        (
            vec!["study", "--scenario-file", "/nonexistent.json"],
            "cannot read",
        ),
        (
            vec![
                "study",
                "--scenario",
                "paper-s1",
                "--symmetries",
                "rot90,flip",
            ],
            "--symmetries: unknown symmetry \"flip\"",
        ),
    ] {
        let out = ridgeline(&args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}

#[test]
fn scenario_files_plan_on_real_terrain_and_match_presets() {
    // The preset written out as a file plans exactly like the preset.
    let common = [
        "--algorithm",
        "mtbo",
        "--seed",
        "3",
        "--iterations",
        "15",
        "--format",
        "json",
    ];
    let from_file = stdout(
        &[
            &["plan", "--scenario-file", "examples/paper-s1.scenario.json"],
            &common[..],
        ]
        .concat(),
    );
    let from_preset = stdout(&[&["plan", "--scenario", "paper-s1"], &common[..]].concat());
    let strip = |s: &str| {
        let mut v: serde_json::Value = serde_json::from_str(s).expect("JSON");
        v["elapsed_seconds"] = serde_json::Value::Null;
        v
    };
    assert_eq!(strip(&from_file), strip(&from_preset));

    // A UTM DEM from ../shared/data (90 m cells, 240–1070 m of relief).
    let out = stdout(&[
        "plan",
        "--scenario-file",
        "examples/jacksboro.scenario.json",
        "--algorithm",
        "gwo",
        "--seed",
        "1",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["feasibility"]["feasible"], true, "{}", v["feasibility"]);
    assert_eq!(
        v["path"][0],
        serde_json::json!([740000.0, 4045000.0, 500.0])
    );
    assert!(
        v["metrics"]["min_terrain_clearance_m"]
            .as_f64()
            .expect("clearance")
            >= 50.0
    );
}

#[test]
fn evaluate_scores_a_given_path_like_the_planner_did() {
    let dir = std::env::temp_dir().join(format!("ridgeline-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let plan = stdout(&[
        "plan",
        "--scenario",
        "paper-s2",
        "--algorithm",
        "dbo",
        "--seed",
        "4",
        "--iterations",
        "30",
        "--format",
        "json",
    ]);
    let plan_file = dir.join("plan.json");
    std::fs::write(&plan_file, &plan).expect("write");
    let scored = stdout(&[
        "evaluate",
        "--scenario",
        "paper-s2",
        "--path",
        plan_file.to_str().expect("utf-8"),
        "--format",
        "json",
    ]);
    let (p, s): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&plan).expect("plan"),
        serde_json::from_str(&scored).expect("score"),
    );
    assert_eq!(p["breakdown"], s["breakdown"]);
    assert_eq!(p["feasibility"], s["feasibility"]);

    // The straight line hits the hill and the columns.
    let line = dir.join("line.json");
    std::fs::write(&line, "[[100, 500, 100], [500, 100, 300]]").expect("write");
    let v: serde_json::Value = serde_json::from_str(&stdout(&[
        "evaluate",
        "--scenario",
        "paper-s1",
        "--path",
        line.to_str().expect("utf-8"),
        "--format",
        "json",
    ]))
    .expect("JSON");
    assert_eq!(violated(&v), ["terrain_clearance", "obstacles"]);

    let bad = dir.join("bad.json");
    std::fs::write(&bad, "[[100, 500, 100], [1500, 100, 300]]").expect("write");
    let out = ridgeline(&[
        "evaluate",
        "--scenario",
        "paper-s1",
        "--path",
        bad.to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/path/1") && err.contains("outside the terrain"),
        "{err}"
    );
}
