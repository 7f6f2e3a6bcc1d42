//! Memory is a budget: requests over the population cap or the memory
//! estimate are refused before they are accepted, and the estimate holds
//! for the real binary's peak RSS at the largest accepted sizes.

use crate::support::process::TempDir;
use crate::support::server::{small_config, start};
use crate::support::{pointers, problem};
use reqwest::StatusCode;
use ridgeline::config::Config;
use ridgeline::optim::{run_bytes, AlgorithmSpec};
use ridgeline::planning::budget::{self, BudgetLimits, RunShape};
use ridgeline::planning::preset;
use serde_json::json;
use std::path::Path;
use std::process::{Command, Stdio};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_million_members_are_refused_before_they_are_accepted() {
    let s = start(small_config()).await;
    let r = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "population": 999_999, "iterations": 1}),
        )
        .await;
    let body = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(body["limit"], "max_population", "{body}");
    assert_eq!(body["limit_value"], 10_000);
    // The memory limit is named too, with the estimate.
    let detail = body["detail"].as_str().unwrap_or("");
    assert!(detail.contains("max_job_memory_mb = 256"), "{body}");
    assert!(detail.contains("MiB at its peak"), "{body}");
    assert_eq!(pointers(&body), ["/population", "/population"]);
    // Nothing was queued.
    let jobs = s.get_json("/v1/jobs").await;
    assert_eq!(jobs["items"], json!([]));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_over_the_memory_limit_is_a_422_naming_it_and_the_estimate() {
    let s = start({
        let mut config = small_config();
        config.limits.max_job_memory_mb = 64;
        config
    })
    .await;
    let mut scenario =
        serde_json::to_value(preset("paper-s1").expect("preset").scenario).expect("scenario");
    scenario["waypoints"] = json!(64);
    // L-SHADE keeps ~5.6 populations: 10,000 × 192 variables is ~85 MiB.
    let big =
        json!({"scenario": scenario, "algorithm": "lshade", "population": 10_000, "iterations": 1});
    let body = problem(
        s.post_json("/v1/jobs", &big).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(body["limit"], "max_job_memory_mb", "{body}");
    assert_eq!(body["limit_value"], 64);
    let message = body["errors"][0]["message"].as_str().unwrap_or("");
    assert!(
        message.contains("population 10000 × 192 variables") && message.contains("MiB"),
        "{body}"
    );
    // Half the population fits.
    let half =
        json!({"scenario": scenario, "algorithm": "lshade", "population": 5_000, "iterations": 1});
    assert_eq!(
        s.post_json("/v1/jobs", &half).await.status(),
        StatusCode::ACCEPTED
    );
    // A study keeps every run's convergence record: 100 runs of 200,000
    // iterations are refused where one such run is not.
    let runs = json!({"scenario": "paper-s1", "algorithms": ["woa"], "population": 2,
                      "iterations": 200_000, "runs": 100});
    let body = problem(
        s.post_json("/v1/studies", &runs).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(body["limit"], "max_job_memory_mb", "{body}");
    assert_eq!(pointers(&body), ["/iterations"]);
}

/// Peak RSS (bytes) of the binary run with `args`: its own VmHWM, which
/// it prints when asked (a parent's `wait4` would also count the address
/// space this test process had when it spawned the child).
fn peak_rss(args: &[&str]) -> u64 {
    let out = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args(args)
        .env("RIDGELINE_REPORT_PEAK_RSS", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("run ridgeline");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "ridgeline {args:?}: {stderr}");
    stderr
        .lines()
        .find_map(|l| {
            l.strip_prefix("peak RSS: ")?
                .strip_suffix(" bytes")?
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("no peak RSS in {stderr:?}"))
}

/// The largest population the default limits accept for `algorithm` at
/// `dimension` variables and `iterations` iterations.
fn largest_accepted(algorithm: &AlgorithmSpec, dimension: usize, iterations: usize) -> usize {
    let defaults = Config::default().service_limits();
    let limits = BudgetLimits {
        max_evaluations: defaults.max_evaluations,
        max_memory_bytes: defaults.max_job_memory_bytes,
        runs_at_once: 2,
    };
    let accepts = |population| {
        let shape = RunShape {
            algorithms: std::slice::from_ref(algorithm),
            population,
            iterations,
            dimension,
            runs: 1,
            tables: 1,
        };
        budget::check(&shape, &limits).is_ok()
    };
    let (mut lo, mut hi) = (algorithm.min_population(), 1_000_000);
    assert!(accepts(lo));
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if accepts(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn scenario_file(dir: &Path, waypoints: usize) -> String {
    let mut scenario =
        serde_json::to_value(preset("paper-s1").expect("preset").scenario).expect("scenario");
    scenario["waypoints"] = json!(waypoints);
    let path = dir.join(format!("paper-s1-{waypoints}.json"));
    std::fs::write(&path, scenario.to_string()).expect("scenario file");
    path.display().to_string()
}

const MIB: f64 = 1024.0 * 1024.0;

/// The real binary's peak RSS above its own baseline (the same command
/// with the smallest population) stays within the estimate plus 8 MiB
/// (allocator slack), for the largest request each algorithm is accepted
/// with: 64 waypoints (192 variables), one iteration. Prints the figures
/// the memory table of docs/operations.md shows.
#[test]
fn the_estimate_bounds_the_peak_rss_of_the_largest_accepted_jobs() {
    let dir = TempDir::new("memory");
    let file = scenario_file(dir.path(), 64);
    let dimension = 192;
    let margin = 8 * 1024 * 1024;
    for name in AlgorithmSpec::NAMES {
        let spec = AlgorithmSpec::from_name(name).expect("algorithm");
        let population = largest_accepted(&spec, dimension, 1);
        assert_eq!(population, 10_000, "{name}: the defaults accept the cap");
        let run = |population: usize| {
            let population = population.to_string();
            peak_rss(&[
                "--threads",
                "2",
                "plan",
                "--scenario-file",
                &file,
                "--algorithm",
                name,
                "--population",
                &population,
                "--iterations",
                "1",
                "--format",
                "json",
            ])
        };
        let baseline = run(spec.min_population());
        let peak = run(population);
        let used = peak.saturating_sub(baseline);
        let estimate = run_bytes(&spec, population, dimension, 1);
        println!(
            "{name}: population {population}, estimate {:.1} MiB, measured {:.1} MiB \
             above a baseline of {:.1} MiB ({:.0} %)",
            estimate as f64 / MIB,
            used as f64 / MIB,
            baseline as f64 / MIB,
            100.0 * used as f64 / estimate as f64
        );
        assert!(
            used <= estimate + margin,
            "{name}: {used} bytes used, estimate {estimate}"
        );
        // And the estimate is not so loose as to refuse what would fit.
        assert!(
            used * 4 >= estimate,
            "{name}: {used} bytes used, estimate {estimate}"
        );
    }
}

/// L-SHADE's archive fills as the run goes (one iteration leaves it
/// nearly empty): the largest accepted run on the paper's 10 waypoints,
/// all 199 iterations.
#[test]
fn the_estimate_bounds_a_full_lshade_run() {
    let spec = AlgorithmSpec::from_name("lshade").expect("lshade");
    let iterations = 199;
    let population = largest_accepted(&spec, 30, iterations);
    assert_eq!(population, 10_000);
    let run = |population: usize, iterations: usize| {
        let (population, iterations) = (population.to_string(), iterations.to_string());
        peak_rss(&[
            "--threads",
            "2",
            "plan",
            "--scenario",
            "paper-s1",
            "--algorithm",
            "lshade",
            "--population",
            &population,
            "--iterations",
            &iterations,
            "--format",
            "json",
        ])
    };
    let baseline = run(4, 1);
    let used = run(population, iterations).saturating_sub(baseline);
    let estimate = run_bytes(&spec, population, 30, iterations);
    println!(
        "lshade: population {population}, {iterations} iterations, 30 variables: estimate \
         {:.1} MiB, measured {:.1} MiB",
        estimate as f64 / MIB,
        used as f64 / MIB
    );
    assert!(used <= estimate + 8 * 1024 * 1024, "{used} > {estimate}");
    assert!(used * 4 >= estimate, "{used} ≪ {estimate}");
}

/// The convergence record: the smallest population for a million
/// iterations would take too long for a test, so 300,000 iterations show
/// the record's share of the estimate holds.
#[test]
fn the_estimate_bounds_a_long_convergence_record() {
    let dir = TempDir::new("memory-record");
    let file = scenario_file(dir.path(), 10);
    let spec = AlgorithmSpec::from_name("woa").expect("woa");
    let run = |iterations: usize| {
        let iterations = iterations.to_string();
        peak_rss(&[
            "--threads",
            "1",
            "plan",
            "--scenario-file",
            &file,
            "--algorithm",
            "woa",
            "--population",
            "2",
            "--iterations",
            &iterations,
            "--format",
            "json",
        ])
    };
    let baseline = run(1);
    let iterations = 300_000;
    let used = run(iterations).saturating_sub(baseline);
    let estimate = run_bytes(&spec, 2, 30, iterations);
    println!(
        "woa: population 2, {iterations} iterations: estimate {:.1} MiB, measured {:.1} MiB",
        estimate as f64 / MIB,
        used as f64 / MIB
    );
    assert!(used <= estimate + 8 * 1024 * 1024, "{used} > {estimate}");
    assert!(used * 4 >= estimate, "{used} ≪ {estimate}");
}
