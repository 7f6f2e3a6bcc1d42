//! Running the real `ridgeline` binary on a SQLite database in a temp
//! directory (or on a store of the caller's), and talking to it over HTTP.

use super::header;
use reqwest::{Client, Response, StatusCode};
use ridgeline::optim::{AlgorithmSpec, Budget, ConvergencePoint, NoObserver};
use ridgeline::planning::{plan, preset, PlanResult, PlanSettings, Scenario};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A directory under the system's temp dir (never the repository's
/// `./data`), removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("ridgeline-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A port that was free a moment ago.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

/// The binary serving `--store sqlite --database DB` on one solver thread.
pub struct Service {
    pub child: Child,
    pub base: String,
    pub client: Client,
}

impl Service {
    /// Starts the binary and waits until it answers `/livez`.
    pub async fn start(db: &Path, port: u16, extra: &[&str]) -> Service {
        let store = [
            "--store".as_ref(),
            "sqlite".as_ref(),
            "--database".as_ref(),
            db.as_os_str(),
        ];
        Service::start_with(&store, &db.with_extension("log"), port, extra).await
    }

    /// Starts the binary on `store` (its `--store` flags), logging to
    /// `log`, and waits until it answers `/livez`.
    pub async fn start_with(
        store: &[&std::ffi::OsStr],
        log: &Path,
        port: u16,
        extra: &[&str],
    ) -> Service {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .expect("log file");
        let child = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
            .arg("serve")
            .args(store)
            .args([
                "--bind",
                &format!("127.0.0.1:{port}"),
                "--solver-threads",
                "1",
            ])
            .args(extra)
            .env("RIDGELINE_LOG", "info")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("spawn ridgeline");
        let mut service = Service {
            child,
            base: format!("http://127.0.0.1:{port}"),
            client: Client::builder()
                .timeout(Duration::from_secs(30))
                .build()
                .expect("client"),
        };
        let until = Instant::now() + Duration::from_secs(60);
        loop {
            if let Ok(r) = service.client.get(service.url("/livez")).send().await {
                if r.status() == StatusCode::OK {
                    return service;
                }
            }
            if let Ok(Some(status)) = service.child.try_wait() {
                panic!("the service exited ({status}) before it answered: see its log");
            }
            assert!(Instant::now() < until, "the service did not come up");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.client.get(self.url(path)).send().await.expect("GET");
        assert_eq!(r.status(), StatusCode::OK, "GET {path}");
        r.json().await.expect("json")
    }

    /// POSTs JSON, with an `Idempotency-Key` if given.
    pub async fn post(&self, path: &str, body: &Value, key: Option<&str>) -> Response {
        let mut request = self.client.post(self.url(path)).json(body);
        if let Some(key) = key {
            request = request.header("idempotency-key", key);
        }
        request.send().await.expect("POST")
    }

    /// Submits a job, expecting 202 + Location, and returns its id.
    pub async fn submit(&self, body: &Value, key: Option<&str>) -> String {
        let r = self.post("/v1/jobs", body, key).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED, "{body}");
        let location = header(&r, "location");
        let job: Value = r.json().await.expect("job");
        let id = job["id"].as_str().expect("id").to_string();
        assert_eq!(location, format!("/v1/jobs/{id}"));
        id
    }

    /// Polls a job until `done(status)` (at most `secs` seconds); the
    /// document has the result's convergence curve.
    pub async fn wait_for(&self, id: &str, secs: u64, done: impl Fn(&str) -> bool) -> Value {
        self.poll(&format!("/v1/jobs/{id}?include=convergence"), secs, done)
            .await
    }

    /// Polls a job or study at `path` until `done(status)` (at most `secs`
    /// seconds); a failure or cancellation fails the test.
    pub async fn poll(&self, path: &str, secs: u64, done: impl Fn(&str) -> bool) -> Value {
        let id = path;
        let until = Instant::now() + Duration::from_secs(secs);
        loop {
            let job = self.get_json(path).await;
            let status = job["status"].as_str().unwrap_or("").to_string();
            if done(&status) {
                return job;
            }
            assert!(
                Instant::now() < until && status != "failed" && status != "cancelled",
                "{id} still {status}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// SIGKILL (what `Child::kill` sends on unix), and reap it.
    pub fn kill(mut self) {
        self.child.kill().expect("kill");
        let _ = self.child.wait();
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .expect("kill -TERM");
        assert!(status.success());
    }

    /// Waits for the process to exit (at most `secs` seconds).
    pub fn wait_exit(mut self, secs: u64) -> ExitStatus {
        let until = Instant::now() + Duration::from_secs(secs);
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                return status;
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                panic!("the service did not exit within {secs} s");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        // Never leave a server behind a failed test.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Iterations of a job that takes a second or two on one solver thread
/// (population 60: 72,000 evaluations).
/// Waits up to `secs` for `child` (spawned with piped stderr) to exit, and
/// returns its status and stderr; a child still running then is killed
/// and the test fails.
pub async fn exit_within(mut child: Child, secs: u64) -> (ExitStatus, String) {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    let status = loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            break status;
        }
        if std::time::Instant::now() > until {
            let _ = child.kill();
            panic!("the process did not stop within {secs} s");
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    };
    let mut stderr = String::new();
    if let Some(mut pipe) = child.stderr.take() {
        use std::io::Read;
        let _ = pipe.read_to_string(&mut stderr);
    }
    (status, stderr)
}

pub const QUICK: usize = 1200;

/// A paper-s1 job body: the paper's scenario with population 60.
pub fn job_body(seed: u64, algorithm: &str, iterations: usize) -> Value {
    serde_json::json!({
        "scenario": "paper-s1",
        "algorithm": algorithm,
        "population": 60,
        "iterations": iterations,
        "seed": seed,
    })
}

/// What an uninterrupted run of [`job_body`] gives, through the library.
pub fn expected(seed: u64, algorithm: &str, iterations: usize) -> PlanResult {
    let p = preset("paper-s1").expect("preset");
    let terrain = ridgeline::terrain::builtin("paper").expect("terrain");
    let problem = ridgeline::planning::Planner::new(Arc::new(
        Scenario::new(p.scenario, Arc::new(terrain)).expect("scenario"),
    ))
    .expect("planner");
    let settings = PlanSettings::job(
        AlgorithmSpec::from_name(algorithm).expect("algorithm"),
        Budget::new(60, iterations),
        seed,
    );
    plan(&problem, &settings, &mut NoObserver).expect("plan")
}

/// Asserts that a finished job's path and cost are bit-identical to `expected`.
pub fn assert_same_result(job: &Value, expected: &PlanResult) {
    let path: Vec<[f64; 3]> = serde_json::from_value(job["result"]["path"].clone()).expect("path");
    assert_eq!(path, expected.path, "{}", job["id"]);
    assert_eq!(
        job["result"]["breakdown"]["total"].as_f64(),
        Some(expected.report.breakdown.total),
        "{}",
        job["id"]
    );
    let curve: Vec<ConvergencePoint> = serde_json::from_value(job["result"]["convergence"].clone())
        .expect("the curve: read the job with ?include=convergence");
    assert_eq!(curve, expected.convergence, "{}", job["id"]);
}
