//! One unit of the queue's work, as the stores keep it: a plan job, a
//! study, or one run of a study. Every run has the same life
//! ([`RunInfo`]); its kind says what it plans and what it ends with.

use super::ids::{BadId, JobId, StudyId};
use super::model::{Job, RunInfo, Study};
use std::fmt;
use std::str::FromStr;

/// What a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RunKind {
    /// A planning job of the API.
    Plan,
    /// A study: it fans out into its runs and ends when they have.
    Study,
    /// One run (algorithm × seed) of a study: planned like a job, shown
    /// only through its study.
    StudyRun,
}

impl RunKind {
    /// How the stores write it.
    pub fn as_str(self) -> &'static str {
        match self {
            RunKind::Plan => "plan",
            RunKind::Study => "study",
            RunKind::StudyRun => "study_run",
        }
    }
}

/// A run's id: a job's (plan jobs and the runs of studies) or a study's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RunId {
    Job(JobId),
    Study(StudyId),
}

impl From<JobId> for RunId {
    fn from(id: JobId) -> Self {
        RunId::Job(id)
    }
}

impl From<StudyId> for RunId {
    fn from(id: StudyId) -> Self {
        RunId::Study(id)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunId::Job(id) => id.fmt(f),
            RunId::Study(id) => id.fmt(f),
        }
    }
}

/// A job's or a study's id, told apart by its prefix.
impl FromStr for RunId {
    type Err = BadId;
    fn from_str(text: &str) -> Result<Self, BadId> {
        text.parse::<JobId>()
            .map(RunId::Job)
            .or_else(|_| text.parse::<StudyId>().map(RunId::Study))
    }
}

/// A run as the service keeps it.
// A run is moved a few times per change of state, never kept in bulk, so
// boxing the larger variant would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Run {
    /// A plan job, or a study's run (`study_run` set).
    Job(Job),
    Study(Study),
}

impl Run {
    pub fn id(&self) -> RunId {
        match self {
            Run::Job(job) => job.id.into(),
            Run::Study(study) => study.id.into(),
        }
    }

    pub fn kind(&self) -> RunKind {
        match self {
            Run::Job(job) if job.study_run.is_some() => RunKind::StudyRun,
            Run::Job(_) => RunKind::Plan,
            Run::Study(_) => RunKind::Study,
        }
    }

    /// Status, scenario, budget, times, lease and owner.
    pub fn info(&self) -> &RunInfo {
        match self {
            Run::Job(job) => &job.run,
            Run::Study(study) => &study.run,
        }
    }

    /// The study this is a run of, if it is one.
    pub fn study(&self) -> Option<StudyId> {
        match self {
            Run::Job(job) => job.study_run.map(|r| r.study),
            Run::Study(_) => None,
        }
    }

    /// The run without its result (listings), cloned without copying it.
    pub fn summary(&self) -> Run {
        match self {
            Run::Job(job) => Run::Job(job.summary()),
            Run::Study(study) => Run::Study(study.summary()),
        }
    }

    pub fn into_job(self) -> Option<Job> {
        match self {
            Run::Job(job) => Some(job),
            Run::Study(_) => None,
        }
    }

    pub fn into_study(self) -> Option<Study> {
        match self {
            Run::Study(study) => Some(study),
            Run::Job(_) => None,
        }
    }
}

impl From<Job> for Run {
    fn from(job: Job) -> Self {
        Run::Job(job)
    }
}

impl From<Study> for Run {
    fn from(study: Study) -> Self {
        Run::Study(study)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::model::StudyRun;
    use crate::jobs::{RunInfo, TerrainId};
    use crate::optim::AlgorithmSpec;

    #[test]
    fn an_id_names_its_kind_and_a_job_with_a_study_is_its_run() {
        let job = JobId::fresh();
        let study = StudyId::fresh();
        assert_eq!(job.to_string().parse(), Ok(RunId::Job(job)));
        assert_eq!(study.to_string().parse(), Ok(RunId::Study(study)));
        assert!("terrain-1".parse::<RunId>().is_err());
        let info = RunInfo::queued(None, "paper-s1".into(), TerrainId::builtin("paper"));
        let plan = Run::Job(Job::new(job, info, AlgorithmSpec::default()));
        assert_eq!((plan.kind(), plan.study()), (RunKind::Plan, None));
        let Run::Job(mut run_of_study) = plan.clone() else {
            unreachable!("made as a job")
        };
        run_of_study.study_run = Some(StudyRun {
            study,
            instance: 0,
            algorithm: 0,
            run: 1,
            max_evaluations: None,
            symmetry: Default::default(),
        });
        let run_of_study = Run::Job(run_of_study);
        assert_eq!(run_of_study.kind(), RunKind::StudyRun);
        assert_eq!(run_of_study.study(), Some(study));
        assert_eq!(run_of_study.id(), RunId::Job(job));
    }
}
