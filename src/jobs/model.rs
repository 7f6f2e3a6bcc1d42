//! What the service keeps about jobs, studies and terrains.

use super::ids::{JobId, StudyId, TerrainId};
use super::owner::Owner;
use super::time::Timestamp;
use crate::optim::{AlgorithmSpec, Budget, StopReason};
use crate::planning::{
    Initialization, PlanResult, PlanSettings, StudyReport, Symmetry, GUIDED_SHARE,
};
use crate::terrain::GeoFrame;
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

    /// The status [`JobStatus::as_str`] names.
    pub fn from_name(name: &str) -> Option<JobStatus> {
        [
            JobStatus::Queued,
            JobStatus::Running,
            JobStatus::Succeeded,
            JobStatus::Failed,
            JobStatus::Cancelled,
        ]
        .into_iter()
        .find(|status| status.as_str() == name)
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

/// Creation, start and end times (RFC 3339, UTC, to the millisecond).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Timestamps {
    pub created_at: Timestamp,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_at: Option<Timestamp>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finished_at: Option<Timestamp>,
}

/// What jobs and studies share: status, scenario, budget, times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunInfo {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub status: JobStatus,
    /// Preset name, or `custom` for an inline scenario.
    pub scenario: String,
    /// Terrain id the scenario flies over.
    pub terrain: TerrainId,
    pub population: usize,
    pub iterations: usize,
    pub seed: u64,
    /// How many times it has started running. Each start after the first
    /// is a restart of the service that stopped it while it ran; after
    /// `--max-attempts` of those it fails instead of running again. A
    /// study starts once (it fans out into runs that count their own).
    #[serde(default)]
    pub attempts: u32,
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
    /// The replica running it and until when its claim holds (running
    /// runs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lease: Option<Lease>,
    /// The id of the API key that submitted it (absent without keys).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub owner: Option<Owner>,
    #[serde(flatten)]
    pub timestamps: Timestamps,
}

/// A replica's claim on a running run. The replica renews it while the
/// run goes on; once it has expired (the replica died, or lost the store),
/// any replica may queue the run again.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct Lease {
    /// The replica's id (`--replica-id`).
    pub replica: String,
    /// This claim's own token: a run claimed again (by the same replica,
    /// after a restart or after it was thought dead) is a new claim, and
    /// the old one can no longer write the run's end.
    pub claim: String,
    /// Unix time in milliseconds after which the claim is void.
    pub expires_at_ms: u64,
}

impl RunInfo {
    /// A run just queued, created now.
    pub fn queued(label: Option<String>, scenario: String, terrain: TerrainId) -> Self {
        RunInfo {
            label,
            status: JobStatus::Queued,
            scenario,
            terrain,
            population: 0,
            iterations: 0,
            seed: 0,
            attempts: 0,
            callback_url: None,
            initialization: Initialization::default(),
            polish: false,
            lease: None,
            owner: None,
            timestamps: Timestamps {
                created_at: Timestamp::now(),
                started_at: None,
                finished_at: None,
            },
        }
    }

    /// Queued → running, stamped and counted as an attempt; false
    /// (unchanged) unless it was queued.
    pub fn start(&mut self) -> bool {
        let queued = self.status == JobStatus::Queued;
        if queued {
            self.status = JobStatus::Running;
            self.timestamps.started_at = Some(Timestamp::now());
            self.attempts = self.attempts.saturating_add(1);
        }
        queued
    }

    /// [`RunInfo::start`] for `lease.replica`, which holds it until the
    /// lease expires; false (unchanged) unless it was queued.
    pub fn claim(&mut self, lease: &Lease) -> bool {
        let started = self.start();
        if started {
            self.lease = Some(lease.clone());
        }
        started
    }

    /// True while it runs under `lease`'s claim (expired or not: only a
    /// requeue takes a run away from its claim).
    pub fn is_held_under(&self, lease: &Lease) -> bool {
        self.status == JobStatus::Running
            && self
                .lease
                .as_ref()
                .is_some_and(|l| l.replica == lease.replica && l.claim == lease.claim)
    }

    /// True when `replica` claimed it (under any claim).
    pub fn is_claimed_by(&self, replica: &str) -> bool {
        self.status == JobStatus::Running
            && self.lease.as_ref().is_some_and(|l| l.replica == replica)
    }

    /// True when it is running without a lease that holds at `now_ms`.
    pub fn lease_expired(&self, now_ms: u64) -> bool {
        self.status == JobStatus::Running
            && self.lease.as_ref().is_none_or(|l| l.expires_at_ms < now_ms)
    }

    /// Running → queued, to be claimed again (from scratch).
    pub fn requeue(&mut self) {
        self.status = JobStatus::Queued;
        self.timestamps.started_at = None;
        self.lease = None;
    }

    /// Sets the final status, stamped; the lease ends with it.
    pub fn finish(&mut self, status: JobStatus) {
        self.status = status;
        self.lease = None;
        self.timestamps.finished_at = Some(Timestamp::now());
    }

    /// When it finished, if it has (the epoch for a finished record that
    /// lacks the time: it is then the oldest, the first retention forgets).
    pub fn ended_at(&self) -> Option<Timestamp> {
        self.status
            .is_finished()
            .then(|| self.timestamps.finished_at.unwrap_or(Timestamp::UNIX_EPOCH))
    }
}

/// A planning job, or one run of a study, as the service keeps it (the
/// API shows it as a [`crate::jobs::JobView`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Job {
    pub id: JobId,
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
    /// Set on the jobs a study fans out into, one per algorithm × run;
    /// the API never shows those jobs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_run: Option<StudyRun>,
}

/// Which run of which study a fanned-out job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StudyRun {
    pub study: StudyId,
    /// Index into the study's generated instances (0 without them).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub instance: usize,
    /// Index into the study's algorithms.
    pub algorithm: usize,
    /// Run number: the run is seeded `run_seed(study seed, run)`.
    pub run: usize,
    /// The study's equal-evaluation budget, if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_evaluations: Option<u64>,
    /// The frame the run plans in: the image of the study's scenario under
    /// this symmetry (records from before frames read as `identity`).
    #[serde(default, skip_serializing_if = "Symmetry::is_identity")]
    pub symmetry: Symmetry,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Job {
    /// A job that has not run yet.
    pub fn new(id: JobId, run: RunInfo, algorithm: AlgorithmSpec) -> Job {
        Job {
            id,
            run,
            algorithm,
            progress: None,
            cancel_requested: false,
            stop_reason: None,
            error: None,
            result: None,
            study_run: None,
        }
    }

    /// The frame the job plans in: its study run's, else the identity.
    pub fn frame(&self) -> Symmetry {
        self.study_run.map_or(Symmetry::Identity, |r| r.symmetry)
    }

    /// What the job plans with, within `budget` (the replica's deadline);
    /// a study's run also within the study's evaluations.
    pub fn plan_settings(&self, mut budget: Budget) -> PlanSettings {
        budget.max_evaluations = self.study_run.and_then(|r| r.max_evaluations);
        PlanSettings {
            algorithm: self.algorithm.clone(),
            budget,
            seed: self.run.seed,
            initialization: self.run.initialization,
            guided_share: GUIDED_SHARE,
            polish: self.run.polish,
        }
    }

    /// The job without its result (listings, event streams), cloned
    /// without copying the result.
    pub fn summary(&self) -> Job {
        Job {
            id: self.id,
            run: self.run.clone(),
            algorithm: self.algorithm.clone(),
            progress: self.progress,
            cancel_requested: self.cancel_requested,
            stop_reason: self.stop_reason,
            error: self.error.clone(),
            result: None,
            study_run: self.study_run,
        }
    }
}

impl Study {
    /// The study without its table (listings).
    pub fn summary(&self) -> Study {
        Study {
            id: self.id,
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

/// A study (algorithms × seeded runs on one scenario) as the service
/// keeps it (the API shows it as a [`crate::jobs::StudyView`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Study {
    pub id: StudyId,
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

/// A registered terrain's metadata: what listings show and quotas count.
/// Its heights stay in the store until a grid is asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainRecord {
    pub id: TerrainId,
    pub builtin: bool,
    pub created_at: Timestamp,
    pub info: TerrainInfo,
    /// The terrain's CRS and WGS 84 footprint; `None` for local-only terrains.
    pub geo: Option<GeoFrame>,
    /// The id of the API key that uploaded it (none for built-ins, or
    /// without keys).
    pub owner: Option<Owner>,
}

/// Terrain metadata as the API shows it.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
pub struct TerrainView {
    /// `terrain-` and a UUIDv7, or `builtin:NAME` for the read-only built-ins.
    pub id: TerrainId,
    pub builtin: bool,
    pub created_at: Timestamp,
    #[serde(flatten)]
    pub info: TerrainInfo,
    /// Coordinate reference system (EPSG code, PROJ string, units) and WGS 84
    /// bounding box; absent for local-only terrains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crs: Option<GeoFrame>,
    /// The id of the API key that uploaded it (absent for built-ins, and
    /// without keys).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub owner: Option<Owner>,
}

impl TerrainRecord {
    pub fn view(&self) -> TerrainView {
        TerrainView {
            id: self.id.clone(),
            builtin: self.builtin,
            created_at: self.created_at,
            info: self.info.clone(),
            crs: self.geo.clone(),
            owner: self.owner.clone(),
        }
    }

    /// Whether a listing of `owner`'s terrains (of every terrain, for
    /// `None`) shows it: built-ins are everyone's.
    pub fn is_visible_in(&self, owner: Option<&Owner>) -> bool {
        self.builtin || owner.is_none_or(|o| self.owner.as_ref() == Some(o))
    }

    /// Bytes its heights take in the store: 4 a cell (f32).
    pub fn stored_bytes(&self) -> u64 {
        stored_bytes(&self.info)
    }
}

/// Bytes the heights of a grid shaped as `info` take in a store.
pub fn stored_bytes(info: &TerrainInfo) -> u64 {
    (info.cols as u64)
        .saturating_mul(info.rows as u64)
        .saturating_mul(std::mem::size_of::<f32>() as u64)
}

/// A terrain with its grid (decoded through the service's cache).
#[derive(Clone, Debug)]
pub struct LoadedTerrain {
    pub record: TerrainRecord,
    pub grid: Arc<Terrain>,
}

/// One page of a listing, newest first.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Page<T> {
    pub items: Vec<T>,
    /// Pass as `cursor` to get the next page; absent on the last page.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<String>,
}

impl<T> Page<T> {
    /// The same page with each item made into a `U` (a record into its view).
    pub fn map<U>(self, f: impl FnMut(T) -> U) -> Page<U> {
        Page {
            items: self.items.into_iter().map(f).collect(),
            next_cursor: self.next_cursor,
        }
    }
}
