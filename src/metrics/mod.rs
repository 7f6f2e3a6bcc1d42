//! Process metrics in the Prometheus (OpenMetrics) text format: HTTP
//! traffic by route template, jobs and studies, the solver queue,
//! objective evaluations, webhook deliveries, build info and the standard
//! `process_*` metrics.
//!
//! Counters and histograms are updated as things happen ([`http`],
//! [`jobs`]); gauges of the queue and the store are read when scraped
//! ([`Metrics::render`]).

mod http;
mod jobs;
mod process;

pub use http::{tag_route, track};

use crate::jobs::JobService;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::metrics::info::Info;
use prometheus_client::registry::Registry;
use std::sync::Mutex;

/// Media type of [`Metrics::render`]'s output.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabels {
    pub method: String,
    /// The route template (`/v1/jobs/{id}`), never the raw path.
    pub route: String,
    pub status: u16,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RouteLabels {
    pub method: String,
    pub route: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct KindLabels {
    /// `job` or `study`.
    pub kind: &'static str,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct StateLabels {
    pub kind: &'static str,
    pub state: &'static str,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct OutcomeLabels {
    /// `delivered`, `failed` (gave up after the last attempt), `dropped`
    /// (delivery queue full) or `retried` (an attempt that failed and will
    /// be retried).
    pub outcome: &'static str,
}

type HistogramFamily<L> = Family<L, Histogram, fn() -> Histogram>;

/// Every metric of the process.
pub struct Metrics {
    registry: Registry,
    /// The unprefixed `process_*` metrics.
    process_registry: Registry,
    process: process::ProcessMetrics,
    pub http_requests: Family<RequestLabels, Counter>,
    pub http_duration: HistogramFamily<RouteLabels>,
    pub finished: Family<StateLabels, Counter>,
    pub run_duration: HistogramFamily<KindLabels>,
    pub run_evaluations: HistogramFamily<KindLabels>,
    /// Evaluations this replica's runs have made, as of the last scrape.
    evaluations: Counter,
    pub webhook_deliveries: Family<OutcomeLabels, Counter>,
    jobs_retained: Family<StateLabels, Gauge>,
    queue_depth: Gauge,
    queue_capacity: Gauge,
    running: Gauge,
    solver_threads: Gauge,
    terrains_decoded: Counter,
    terrain_cache_bytes: Gauge,
    terrain_cache_entries: Gauge,
    terrains_stored: Gauge,
    terrain_stored_bytes: Gauge,
    /// Serialises scrapes, so concurrent ones add each rise once.
    scrape: Mutex<()>,
}

fn latency_histogram() -> Histogram {
    // 1 ms … ~16 s
    Histogram::new(exponential_buckets(0.001, 2.0, 15))
}

fn run_seconds_histogram() -> Histogram {
    // 10 ms … ~45 min
    Histogram::new(exponential_buckets(0.01, 2.5, 14))
}

fn evaluations_histogram() -> Histogram {
    // 100 … ~10^8
    Histogram::new(exponential_buckets(100.0, 4.0, 11))
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics::new()
    }
}

impl Metrics {
    pub fn new() -> Metrics {
        let mut registry = Registry::with_prefix("ridgeline");
        let m = Metrics {
            registry: Registry::default(),
            process_registry: Registry::default(),
            process: process::ProcessMetrics::default(),
            http_requests: Family::default(),
            http_duration: Family::new_with_constructor(latency_histogram),
            finished: Family::default(),
            run_duration: Family::new_with_constructor(run_seconds_histogram),
            run_evaluations: Family::new_with_constructor(evaluations_histogram),
            evaluations: Counter::default(),
            webhook_deliveries: Family::default(),
            jobs_retained: Family::default(),
            queue_depth: Gauge::default(),
            queue_capacity: Gauge::default(),
            running: Gauge::default(),
            solver_threads: Gauge::default(),
            terrains_decoded: Counter::default(),
            terrain_cache_bytes: Gauge::default(),
            terrain_cache_entries: Gauge::default(),
            terrains_stored: Gauge::default(),
            terrain_stored_bytes: Gauge::default(),
            scrape: Mutex::new(()),
        };
        registry.register(
            "build",
            "Build information",
            Info::new(vec![("version", env!("CARGO_PKG_VERSION"))]),
        );
        registry.register(
            "http_requests",
            "HTTP requests by method, route template and status",
            m.http_requests.clone(),
        );
        registry.register(
            "http_request_duration_seconds",
            "HTTP request latency by method and route template",
            m.http_duration.clone(),
        );
        registry.register(
            "finished",
            "Jobs and studies that reached a final state, by kind and state",
            m.finished.clone(),
        );
        registry.register(
            "run_duration_seconds",
            "Wall time of finished jobs and studies from start to end",
            m.run_duration.clone(),
        );
        registry.register(
            "run_evaluations",
            "Objective evaluations used by finished jobs and studies",
            m.run_evaluations.clone(),
        );
        registry.register(
            "objective_evaluations",
            "Objective evaluations of the jobs and study runs this replica has run, running ones so far",
            m.evaluations.clone(),
        );
        registry.register(
            "jobs",
            "Jobs in the store by state",
            m.jobs_retained.clone(),
        );
        registry.register(
            "queue_depth",
            "Jobs, studies and started studies' runs waiting for a solver thread",
            m.queue_depth.clone(),
        );
        registry.register(
            "queue_capacity",
            "Most jobs and studies that may wait (queue_length)",
            m.queue_capacity.clone(),
        );
        registry.register(
            "running",
            "Jobs and studies on a solver thread now",
            m.running.clone(),
        );
        registry.register(
            "solver_threads",
            "Threads of the solver pool",
            m.solver_threads.clone(),
        );
        registry.register(
            "terrains_decoded",
            "Terrain grids decoded from the store since start (cache misses)",
            m.terrains_decoded.clone(),
        );
        registry.register(
            "terrain_cache_bytes",
            "Bytes of decoded terrain grids the cache holds (terrain_cache_mb bounds it)",
            m.terrain_cache_bytes.clone(),
        );
        registry.register(
            "terrain_cache_entries",
            "Decoded terrain grids the cache holds",
            m.terrain_cache_entries.clone(),
        );
        registry.register(
            "terrains_stored",
            "Uploaded terrains in the store (max_terrains bounds it)",
            m.terrains_stored.clone(),
        );
        registry.register(
            "terrain_stored_bytes",
            "Bytes of heights of the uploaded terrains (max_terrain_bytes bounds it)",
            m.terrain_stored_bytes.clone(),
        );
        registry.register(
            "webhook_deliveries",
            "Webhook deliveries by outcome",
            m.webhook_deliveries.clone(),
        );
        // Known label sets start at 0, so rates work from the first scrape.
        for outcome in ["delivered", "retried", "failed", "dropped"] {
            let _ = m
                .webhook_deliveries
                .get_or_create(&OutcomeLabels { outcome });
        }
        for kind in ["job", "study"] {
            for state in ["succeeded", "failed", "cancelled"] {
                let _ = m.finished.get_or_create(&StateLabels { kind, state });
            }
        }
        let mut process_registry = Registry::default();
        // Off Linux (or without /proc) they are left out, not exported as 0.
        if process::read().is_some() {
            m.process.register(&mut process_registry);
        }
        Metrics {
            registry,
            process_registry,
            ..m
        }
    }

    /// Counts one webhook outcome.
    pub fn webhook(&self, outcome: &'static str) {
        self.webhook_deliveries
            .get_or_create(&OutcomeLabels { outcome })
            .inc();
    }

    /// The exposition, with the gauges read from `service` now.
    pub fn render(&self, service: &JobService) -> String {
        self.refresh(service);
        use prometheus_client::encoding::text::{encode_eof, encode_registry};
        let mut out = String::new();
        let encoded = encode_registry(&mut out, &self.registry)
            .and_then(|()| encode_registry(&mut out, &self.process_registry))
            .and_then(|()| encode_eof(&mut out));
        if encoded.is_err() {
            tracing::error!("metrics could not be encoded");
        }
        out
    }

    fn refresh(&self, service: &JobService) {
        let pool = service.pool_stats();
        self.queue_depth.set(pool.queued as i64);
        self.queue_capacity.set(pool.queue_length as i64);
        self.running.set(pool.running as i64);
        self.solver_threads.set(pool.solver_threads as i64);
        let cache = service.terrain_cache_stats();
        self.terrain_cache_bytes.set(cache.bytes as i64);
        self.terrain_cache_entries.set(cache.entries as i64);
        if let Ok(usage) = service.terrains().usage() {
            self.terrains_stored.set(usage.count as i64);
            self.terrain_stored_bytes.set(usage.bytes as i64);
        }
        let counts = jobs::count_jobs(service);
        for (state, n) in counts.by_state {
            self.jobs_retained
                .get_or_create(&StateLabels { kind: "job", state })
                .set(n as i64);
        }
        let _scrape = self
            .scrape
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // Under the lock, so concurrent scrapes add each rise once.
        self.terrains_decoded
            .inc_by(cache.decoded.saturating_sub(self.terrains_decoded.get()));
        // The runner adds every iteration's evaluations as it ends, so the
        // counter rises while runs run and any number of scrapers see the
        // same one; `rate()` of it is the evaluation rate.
        self.evaluations
            .inc_by(service.evaluations().saturating_sub(self.evaluations.get()));
        self.process.refresh();
    }
}
