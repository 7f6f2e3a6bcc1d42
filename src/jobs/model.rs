//! What the service keeps about jobs, studies and terrains.

use super::time::now_rfc3339;
use crate::geo::GeoFrame;
use crate::optim::{AlgorithmSpec, StopReason};
use crate::planning::plan::PlanResult;
use crate::planning::scenario::Scenario;
use crate::planning::study::StudyReport;
use crate::planning::Initialization;
use crate::terrain::{Terrain, TerrainInfo};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use utoipa::ToSchema;

/// Where a job or study is in its life: `queued → running → succeeded |
/// failed | cancelled`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    /// True once the job can no longer change.
    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }
}

/// Progress of a running job, updated after every iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobProgress {
    /// Iterations completed so far.
    pub iteration: usize,
    /// Iterations the job asked for.
    pub max_iterations: usize,
    /// Objective evaluations used so far.
    pub evaluations: u64,
    /// Best cost found so far (`null` while nothing finite was found).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub best_cost: f64,
}

/// Creation, start and end times (RFC 3339, UTC).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Timestamps {
    pub created_at: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_at: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finished_at: Option<String>,
}

/// What jobs and studies share: identity, status, scenario, budget, times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunInfo {
    /// `job-N` or `study-N`.
    pub id: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub status: JobStatus,
    /// Preset name, or `custom` for an inline scenario.
    pub scenario: String,
    /// Terrain id the scenario flies over.
    pub terrain: String,
    pub population: usize,
    pub iterations: usize,
    pub seed: u64,
    /// Where the final job (or study) is POSTed when it ends (webhook).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub callback_url: Option<String>,
    /// Where the initial populations come from (records from before the
    /// guided start read as `random`, which is how they ran).
    #[serde(default = "Initialization::random")]
    pub initialization: Initialization,
    /// Whether the optimizer's path is polished (records from before
    /// polishing read as false).
    #[serde(default)]
    pub polish: bool,
    #[serde(flatten)]
    pub timestamps: Timestamps,
}

impl RunInfo {
    /// A run just queued, created now.
    pub fn queued(id: String, label: Option<String>, scenario: String, terrain: String) -> Self {
        RunInfo {
            id,
            label,
            status: JobStatus::Queued,
            scenario,
            terrain,
            population: 0,
            iterations: 0,
            seed: 0,
            callback_url: None,
            initialization: Initialization::default(),
            polish: false,
            timestamps: Timestamps {
                created_at: now_rfc3339(),
                ..Timestamps::default()
            },
        }
    }

    /// Queued → running, stamped; false (unchanged) unless it was queued.
    pub fn start(&mut self) -> bool {
        let queued = self.status == JobStatus::Queued;
        if queued {
            self.status = JobStatus::Running;
            self.timestamps.started_at = Some(now_rfc3339());
        }
        queued
    }

    /// Sets the final status, stamped.
    pub fn finish(&mut self, status: JobStatus) {
        self.status = status;
        self.timestamps.finished_at = Some(now_rfc3339());
    }
}

/// A planning job as the API shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Job {
    #[serde(flatten)]
    pub run: RunInfo,
    pub algorithm: AlgorithmSpec,
    /// Present once the job has run an iteration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress: Option<JobProgress>,
    /// True once a cancellation was asked for (DELETE).
    pub cancel_requested: bool,
    /// Why the optimizer stopped (finished jobs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<StopReason>,
    /// What went wrong (failed jobs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The best path with its report (succeeded, and cancelled after a first iteration).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<PlanResult>,
    /// The validated scenario the job flies, for its pictures (not part of
    /// the API's JSON; absent for a job read back without it).
    #[serde(skip)]
    pub scenario: Option<KeptScenario>,
}

/// A job's scenario with its terrain, shared and never serialised. Two are
/// equal when they are the same allocation; Debug leaves out the heights.
#[derive(Clone)]
pub struct KeptScenario(pub Arc<Scenario>);

impl PartialEq for KeptScenario {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl std::fmt::Debug for KeptScenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "KeptScenario({})", self.0.spec().terrain)
    }
}

impl Job {
    /// The job without its result (listings, event streams), cloned
    /// without copying the result.
    pub fn summary(&self) -> Job {
        Job {
            run: self.run.clone(),
            algorithm: self.algorithm.clone(),
            progress: self.progress,
            cancel_requested: self.cancel_requested,
            stop_reason: self.stop_reason,
            error: self.error.clone(),
            result: None,
            scenario: self.scenario.clone(),
        }
    }
}

impl Study {
    /// The study without its table (listings).
    pub fn summary(&self) -> Study {
        Study {
            run: self.run.clone(),
            algorithms: self.algorithms.clone(),
            runs: self.runs,
            progress: self.progress,
            cancel_requested: self.cancel_requested,
            error: self.error.clone(),
            result: None,
        }
    }
}

/// Progress of a study: finished runs out of all algorithm × run tasks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StudyProgress {
    pub completed_runs: usize,
    pub total_runs: usize,
}

/// A study (algorithms × seeded runs on one scenario) as the API shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Study {
    #[serde(flatten)]
    pub run: RunInfo,
    /// Algorithm names, in table order.
    pub algorithms: Vec<String>,
    /// Seeded runs per algorithm.
    pub runs: usize,
    pub progress: StudyProgress,
    /// True once a cancellation was asked for (DELETE); absent in records
    /// written before studies could be cancelled.
    #[serde(default)]
    pub cancel_requested: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The comparison table, the same as `ridgeline study --format json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<StudyReport>,
}

/// A registered terrain: its grid and when it came.
#[derive(Clone, Debug)]
pub struct TerrainRecord {
    pub id: String,
    pub builtin: bool,
    pub created_at: String,
    pub terrain: Arc<Terrain>,
    /// The terrain's CRS and WGS 84 footprint; `None` for local-only terrains.
    pub geo: Option<GeoFrame>,
}

/// Terrain metadata as the API shows it.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
pub struct TerrainView {
    /// `terrain-N`, or `builtin:NAME` for the read-only built-ins.
    pub id: String,
    pub builtin: bool,
    pub created_at: String,
    #[serde(flatten)]
    pub info: TerrainInfo,
    /// Coordinate reference system (EPSG code, PROJ string, units) and WGS 84
    /// bounding box; absent for local-only terrains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crs: Option<GeoFrame>,
}

impl TerrainRecord {
    pub fn view(&self) -> TerrainView {
        TerrainView {
            id: self.id.clone(),
            builtin: self.builtin,
            created_at: self.created_at.clone(),
            info: self.terrain.info(),
            crs: self.geo.clone(),
        }
    }
}

/// One page of a listing, newest first.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Page<T> {
    pub items: Vec<T>,
    /// Pass as `cursor` to get the next page; absent on the last page.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<String>,
}
