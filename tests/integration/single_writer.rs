//! One server per SQLite file, with two real processes: the second refuses
//! to start and says why; once the first is gone (even killed), the lock
//! is free again.

use crate::support::process::{exit_within, free_port, Service, TempDir};
use std::process::{Command, Stdio};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_server_on_the_same_database_refuses_to_start() {
    let dir = TempDir::new("single-writer");
    let db = dir.path().join("r.db");
    let first = Service::start(&db, free_port(), &[]).await;

    let second = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args(["serve", "--store", "sqlite", "--database"])
        .arg(&db)
        .args(["--bind", &format!("127.0.0.1:{}", free_port())])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn the second server");
    let (status, stderr) = exit_within(second, 30).await;
    assert!(!status.success(), "{stderr}");
    let lock = format!("{}.lock", db.display());
    for needle in [
        "one server per SQLite file",
        lock.as_str(),
        &format!("(pid {})", first.child.id()),
    ] {
        assert!(stderr.contains(needle), "{needle:?} missing from: {stderr}");
    }

    // The first one is untouched and still takes jobs.
    let id = first
        .submit(
            &serde_json::json!({"scenario": "paper-s1", "population": 10, "iterations": 5}),
            None,
        )
        .await;
    first.wait_for(&id, 60, |s| s == "succeeded").await;

    // A killed server leaves no stale lock: the kernel drops it.
    first.kill();
    let again = Service::start(&db, free_port(), &[]).await;
    let job = again.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(job["status"], "succeeded");
}
