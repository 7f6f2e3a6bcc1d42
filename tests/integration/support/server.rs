//! The service in-process on 127.0.0.1:0, built by the production
//! composition root ([`Application::build`]: recovery, retention and
//! listeners included) on a memory store, and a reqwest client that sends
//! the API key when set.

use super::header;
use reqwest::{Client, RequestBuilder, Response, StatusCode};
use ridgeline::api::Application;
use ridgeline::config::{Config, StoreKind};
use serde_json::Value;
use std::time::{Duration, Instant};

pub struct Server {
    pub base: String,
    pub client: Client,
    /// Sent as `Authorization: Bearer` when set.
    pub key: Option<String>,
    _stop: tokio::sync::oneshot::Sender<()>,
}

/// The defaults, on two solver threads.
pub fn small_config() -> Config {
    let mut config = Config::default();
    config.server.solver_threads = Some(2);
    config
}

/// Serves `config` until the returned server is dropped, on a free port
/// of 127.0.0.1 and a memory store (the tests that need a file run the
/// binary, see `support::process`).
pub async fn start(mut config: Config) -> Server {
    config.server.bind = "127.0.0.1:0".parse().expect("address");
    config.store.kind = StoreKind::Memory;
    let app = Application::build(config).await.expect("application");
    let addr = app.local_addr().expect("addr");
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(app.run_until_stopped(async {
        let _ = stopped.await;
    }));
    Server {
        base: format!("http://{addr}"),
        client: Client::new(),
        key: None,
        _stop: stop,
    }
}

/// A quick job on a paper scenario.
pub fn small_job() -> Value {
    serde_json::json!({"scenario": "paper-s1", "population": 10, "iterations": 5, "seed": 3})
}

fn is_final(status: &str) -> bool {
    matches!(status, "succeeded" | "failed" | "cancelled")
}

impl Server {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn keyed(&self, request: RequestBuilder) -> RequestBuilder {
        match &self.key {
            Some(key) => request.bearer_auth(key),
            None => request,
        }
    }

    pub async fn get(&self, path: &str) -> Response {
        self.keyed(self.client.get(self.url(path)))
            .send()
            .await
            .expect("GET")
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert_eq!(r.status(), StatusCode::OK, "GET {path}");
        r.json().await.expect("json")
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> Response {
        self.keyed(self.client.post(self.url(path)).json(body))
            .send()
            .await
            .expect("POST")
    }

    /// POSTs a body with a content type.
    pub async fn post_bytes(&self, path: &str, content_type: &str, body: Vec<u8>) -> Response {
        self.keyed(self.client.post(self.url(path)))
            .header("content-type", content_type)
            .body(body)
            .send()
            .await
            .expect("POST")
    }

    pub async fn delete(&self, path: &str) -> Response {
        self.keyed(self.client.delete(self.url(path)))
            .send()
            .await
            .expect("DELETE")
    }

    /// POSTs JSON expecting 202 with a `Location` naming the new resource,
    /// and returns it.
    pub async fn accepted(&self, path: &str, body: &Value) -> Value {
        let r = self.post_json(path, body).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED, "{body}");
        let location = header(&r, "location");
        let created: Value = r.json().await.expect("json");
        let id = created["id"].as_str().expect("id");
        assert_eq!(location, format!("{path}/{id}"));
        created
    }

    /// Polls any resource with a `status` until `done(status)`, for at most
    /// `secs` seconds; a status of `failed` that `done` does not accept
    /// fails at once.
    pub async fn poll(&self, path: &str, secs: u64, done: impl Fn(&str) -> bool) -> Value {
        let until = Instant::now() + Duration::from_secs(secs);
        loop {
            let v = self.get_json(path).await;
            let status = v["status"].as_str().unwrap_or("");
            if done(status) {
                return v;
            }
            assert!(
                Instant::now() < until && status != "failed",
                "{path} still {status}: {v}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Polls `path` until its `status` is final, for at most `secs` seconds.
    pub async fn wait_finished(&self, path: &str, secs: u64) -> Value {
        self.poll(path, secs, is_final).await
    }

    /// Submits a job (202) and waits until it has succeeded.
    pub async fn run_job(&self, body: &Value) -> Value {
        let job = self.accepted("/v1/jobs", body).await;
        let path = format!("/v1/jobs/{}", job["id"].as_str().expect("id"));
        self.poll(&path, 180, |s| {
            assert!(s != "cancelled", "{path} was cancelled");
            s == "succeeded"
        })
        .await
    }

    /// Uploads a DEM, expecting 201, and returns the terrain.
    pub async fn upload(&self, query: &str, content_type: &str, body: Vec<u8>) -> Value {
        let r = self
            .post_bytes(&format!("/v1/terrains{query}"), content_type, body)
            .await;
        let status = r.status();
        let v: Value = r.json().await.expect("json");
        assert_eq!(status, StatusCode::CREATED, "{v}");
        v
    }
}
