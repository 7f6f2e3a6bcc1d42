//! Pictures over a real socket and from the CLI: every SVG is well-formed
//! XML, draws the path with one vertex per path point, and unknown or
//! unfinished resources answer with problems.

use crate::support::problem;
use crate::support::server::{start, Server};
use reqwest::StatusCode;
use ridgeline::config::Config;
use serde_json::{json, Value};

/// The service on `solver_threads` solver threads.
async fn start_on(solver_threads: usize) -> Server {
    start({
        let mut config = Config::default();
        config.server.solver_threads = Some(solver_threads);
        config
    })
    .await
}

impl Server {
    /// Polls until the resource's status is final, for at most 60 s.
    async fn finished(&self, path: &str) -> Value {
        self.wait_finished(path, 60).await
    }

    /// GET an SVG: 200, `image/svg+xml`, and the body.
    async fn svg(&self, path: &str) -> String {
        let r = self.get(path).await;
        assert_eq!(r.status(), StatusCode::OK, "GET {path}");
        assert_eq!(
            r.headers()["content-type"].to_str().expect("ascii"),
            "image/svg+xml",
            "{path}"
        );
        r.text().await.expect("text")
    }
}

/// Parses `svg` as XML and checks it is an SVG document.
fn parse(svg: &str) -> roxmltree::Document<'_> {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(
        root.tag_name().namespace(),
        Some("http://www.w3.org/2000/svg")
    );
    doc
}

/// The vertices of the element with `id`, from its `points` attribute.
fn vertices(doc: &roxmltree::Document<'_>, id: &str) -> Vec<(f64, f64)> {
    let node = doc
        .descendants()
        .find(|n| n.attribute("id") == Some(id))
        .unwrap_or_else(|| panic!("no element with id {id}"));
    assert_eq!(node.tag_name().name(), "polyline");
    node.attribute("points")
        .expect("points")
        .split_whitespace()
        .map(|pair| {
            let (x, y) = pair.split_once(',').expect("x,y");
            (x.parse().expect("x"), y.parse().expect("y"))
        })
        .collect()
}

fn count(doc: &roxmltree::Document<'_>, f: impl Fn(&roxmltree::Node<'_, '_>) -> bool) -> usize {
    doc.descendants().filter(|n| f(n)).count()
}

#[tokio::test]
async fn a_finished_jobs_pictures_draw_its_path() {
    let server = start_on(2).await;
    let job = server
        .accepted(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "population": 20, "iterations": 30, "seed": 3}),
        )
        .await;
    let id = job["id"].as_str().expect("id");
    let job = server.finished(&format!("/v1/jobs/{id}")).await;
    assert_eq!(job["status"], "succeeded");
    let path = job["result"]["path"].as_array().expect("path");
    assert_eq!(path.len(), 12, "start, 10 waypoints, goal");

    let map = server.svg(&format!("/v1/jobs/{id}/map.svg")).await;
    let doc = parse(&map);
    let drawn = vertices(&doc, "path");
    assert_eq!(drawn.len(), path.len());
    // The map is north-up: the start (100, 500) lies left of and above
    // the goal (500, 100).
    let (start, goal) = (drawn[0], drawn[drawn.len() - 1]);
    assert!(start.0 < goal.0 && start.1 < goal.1, "{start:?} {goal:?}");
    assert_eq!(
        count(&doc, |n| n.is_element()
            && n.parent().and_then(|p| p.attribute("id"))
                == Some("obstacles")),
        5,
        "paper-s1 has 5 obstacles"
    );
    for id in ["start", "goal", "hillshade", "waypoints"] {
        assert_eq!(count(&doc, |n| n.attribute("id") == Some(id)), 1, "{id}");
    }
    let href = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("hillshade"))
        .and_then(|n| n.attribute("href"))
        .expect("href");
    assert!(href.starts_with("data:image/png;base64,"));
    assert!(map.len() < 1_000_000, "map is {} bytes", map.len());

    let profile = server.svg(&format!("/v1/jobs/{id}/profile.svg")).await;
    let doc = parse(&profile);
    let drawn = vertices(&doc, "path");
    assert_eq!(drawn.len(), path.len());
    // Distance along the path only grows.
    assert!(drawn.windows(2).all(|w| w[1].0 >= w[0].0));
    for id in ["ground", "clearance", "altitude-min", "altitude-max"] {
        assert_eq!(count(&doc, |n| n.attribute("id") == Some(id)), 1, "{id}");
    }

    let convergence = server.svg(&format!("/v1/jobs/{id}/convergence.svg")).await;
    let doc = parse(&convergence);
    let curves: Vec<_> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("curve"))
        .collect();
    assert_eq!(curves.len(), 1);
    assert_eq!(curves[0].attribute("data-name"), Some("nqsma"));
    let points = curves[0].attribute("points").expect("points");
    assert_eq!(points.split_whitespace().count(), 31, "iterations 0..=30");
}

#[tokio::test]
async fn terrain_previews_and_study_curves() {
    let server = start_on(2).await;
    let preview = server.svg("/v1/terrains/builtin:paper/preview.svg").await;
    let doc = parse(&preview);
    assert_eq!(count(&doc, |n| n.attribute("id") == Some("hillshade")), 1);
    assert_eq!(count(&doc, |n| n.attribute("id") == Some("path")), 0);

    let study = server
        .accepted(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["nqsma", "gwo", "woa"],
                    "runs": 2, "population": 10, "iterations": 15}),
        )
        .await;
    let id = study["id"].as_str().expect("id");
    let study = server.finished(&format!("/v1/studies/{id}")).await;
    assert_eq!(study["status"], "succeeded");
    let svg = server
        .svg(&format!("/v1/studies/{id}/convergence.svg"))
        .await;
    let doc = parse(&svg);
    let names: Vec<&str> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("curve"))
        .filter_map(|n| n.attribute("data-name"))
        .collect();
    assert_eq!(names, vec!["nqsma", "gwo", "woa"]);
}

#[tokio::test]
async fn unknown_ids_are_404_and_unfinished_jobs_409() {
    let server = start_on(1).await;
    for path in [
        "/v1/jobs/job-99/map.svg",
        "/v1/jobs/job-99/profile.svg",
        "/v1/jobs/job-99/convergence.svg",
        "/v1/studies/study-99/convergence.svg",
        "/v1/terrains/terrain-99/preview.svg",
        "/v1/terrains/builtin:nowhere/preview.svg",
    ] {
        let body = problem(server.get(path).await, StatusCode::NOT_FOUND).await;
        assert!(
            body["detail"].as_str().expect("detail").contains("99") || path.contains("nowhere")
        );
    }

    // One solver thread: a long job keeps the next one queued.
    let long = json!({"scenario": "paper-s1", "population": 50, "iterations": 30000});
    let first = server.accepted("/v1/jobs", &long).await;
    let second = server.accepted("/v1/jobs", &long).await;
    let id = second["id"].as_str().expect("id");
    for picture in ["profile.svg", "convergence.svg"] {
        let body = problem(
            server.get(&format!("/v1/jobs/{id}/{picture}")).await,
            StatusCode::CONFLICT,
        )
        .await;
        assert!(body["detail"]
            .as_str()
            .expect("detail")
            .contains("no result"));
    }
    // The map of a job without a result shows its scenario alone.
    let map = server.svg(&format!("/v1/jobs/{id}/map.svg")).await;
    let doc = parse(&map);
    assert_eq!(count(&doc, |n| n.attribute("id") == Some("path")), 0);
    assert_eq!(count(&doc, |n| n.attribute("id") == Some("start")), 1);

    let study = server
        .accepted(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 1, "population": 10, "iterations": 5}),
        )
        .await;
    let sid = study["id"].as_str().expect("id");
    problem(
        server
            .get(&format!("/v1/studies/{sid}/convergence.svg"))
            .await,
        StatusCode::CONFLICT,
    )
    .await;

    for job in [&second, &first] {
        let id = job["id"].as_str().expect("id");
        let r = server.delete(&format!("/v1/jobs/{id}")).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED);
    }
    server
        .finished(&format!("/v1/jobs/{}", first["id"].as_str().expect("id")))
        .await;
    server.finished(&format!("/v1/studies/{sid}")).await;
}

#[tokio::test]
async fn the_browser_view_is_served_self_contained() {
    let server = start_on(1).await;
    let r = server.get("/ui").await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers()["content-type"]
        .to_str()
        .expect("ascii")
        .starts_with("text/html"));
    let html = r.text().await.expect("html");
    assert!(html.contains("id=\"api-key\""));
    // Nothing is loaded from another origin.
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "{html}"
    );
    for (path, media) in [
        ("/ui/app.js", "text/javascript"),
        ("/ui/app.css", "text/css"),
    ] {
        let r = server.get(path).await;
        assert_eq!(r.status(), StatusCode::OK, "{path}");
        assert!(r.headers()["content-type"]
            .to_str()
            .expect("ascii")
            .starts_with(media));
        let text = r.text().await.expect("text");
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{path}"
        );
    }
    let js = server.get("/ui/app.js").await.text().await.expect("js");
    // Every request goes through the helper that adds the key.
    assert!(js.contains("'Authorization'] = 'Bearer ' + key"));
    assert!(
        !js.contains("EventSource("),
        "EventSource cannot send the key"
    );
}

#[test]
fn plan_and_study_plot_write_their_files() {
    let dir = std::env::temp_dir().join(format!("ridgeline-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bin = env!("CARGO_BIN_EXE_ridgeline");
    let dir_arg = dir.to_str().expect("utf-8 dir");
    let out = std::process::Command::new(bin)
        .args([
            "plan",
            "--scenario",
            "paper-s1",
            "--population",
            "15",
            "--iterations",
            "20",
        ])
        .args(["--format", "json", "--plot", dir_arg])
        .output()
        .expect("run plan");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let plan: Value = serde_json::from_slice(&out.stdout).expect("stdout stays JSON");
    let n = plan["path"].as_array().expect("path").len();
    for name in ["map.svg", "profile.svg"] {
        let text = std::fs::read_to_string(dir.join(name)).expect(name);
        assert_eq!(vertices(&parse(&text), "path").len(), n, "{name}");
    }
    parse(&std::fs::read_to_string(dir.join("convergence.svg")).expect("convergence"));

    let out = std::process::Command::new(bin)
        .args([
            "study",
            "--scenario",
            "paper-s1",
            "--runs",
            "2",
            "--population",
            "10",
        ])
        .args([
            "--iterations",
            "10",
            "--algorithms",
            "nqsma,gwo",
            "--plot",
            dir_arg,
        ])
        .output()
        .expect("run study");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("study-convergence.svg")).expect("study svg");
    let doc = parse(&text);
    assert_eq!(count(&doc, |n| n.attribute("class") == Some("curve")), 2);
    let _ = std::fs::remove_dir_all(&dir);
}
