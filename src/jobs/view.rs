//! Jobs and studies as clients see them (API responses, event streams,
//! webhook bodies), built from the stored records: what the service keeps
//! to run and settle a run (a study run's link to its study) stays out.
//! Both still flatten the stored [`RunInfo`], so a change there is still a
//! change of the contract.
//!
//! Their OpenAPI names are `Job` and `Study`, the names clients were
//! generated with (`api::types::JobDetail` is the schema `JobView`).

use super::ids::{JobId, StudyId};
use super::model::{Job, JobProgress, RunInfo, Study, StudyProgress};
use crate::optim::{AlgorithmSpec, StopReason};
use crate::planning::{PlanResult, StudyReport};
use serde::Serialize;
use utoipa::ToSchema;

/// A planning job.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
#[schema(as = Job)]
pub struct JobView {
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
}

impl JobView {
    /// The job with its result's convergence curve (`?include=convergence`).
    pub fn with_convergence(job: Job) -> JobView {
        JobView {
            id: job.id,
            run: job.run,
            algorithm: job.algorithm,
            progress: job.progress,
            cancel_requested: job.cancel_requested,
            stop_reason: job.stop_reason,
            error: job.error,
            result: job.result,
        }
    }
}

/// The job as documents carry it by default: without the convergence curve,
/// which `GET /v1/jobs/{id}/convergence` serves.
impl From<Job> for JobView {
    fn from(job: Job) -> Self {
        let mut view = JobView::with_convergence(job);
        view.result = view.result.map(PlanResult::without_convergence);
        view
    }
}

impl From<&Job> for JobView {
    fn from(job: &Job) -> Self {
        JobView::from(job.clone())
    }
}

/// A study: algorithms × seeded runs on one scenario.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
#[schema(as = Study)]
pub struct StudyView {
    pub id: StudyId,
    #[serde(flatten)]
    pub run: RunInfo,
    /// Algorithm names, in table order.
    pub algorithms: Vec<String>,
    /// Seeded runs per algorithm.
    pub runs: usize,
    pub progress: StudyProgress,
    /// True once a cancellation was asked for (DELETE).
    pub cancel_requested: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The comparison table, the same as `ridgeline study --format json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<StudyReport>,
}

impl From<Study> for StudyView {
    fn from(study: Study) -> Self {
        StudyView {
            id: study.id,
            run: study.run,
            algorithms: study.algorithms,
            runs: study.runs,
            progress: study.progress,
            cancel_requested: study.cancel_requested,
            error: study.error,
            result: study.result,
        }
    }
}

impl From<&Study> for StudyView {
    fn from(study: &Study) -> Self {
        StudyView::from(study.clone())
    }
}
