//! Job and study metrics: counted when a run ends ([`JobEvents`]), and the
//! store's jobs by state counted when scraped.

use super::{KindLabels, Metrics, StateLabels};
use crate::jobs::{Caller, Job, JobEvents, JobService, JobStatus, RunInfo, Study};

/// Page size when counting the store's jobs.
const COUNT_PAGE: usize = 500;

/// The store's jobs by state.
pub struct JobCounts {
    pub by_state: Vec<(&'static str, u64)>,
}

const STATES: [JobStatus; 5] = [
    JobStatus::Queued,
    JobStatus::Running,
    JobStatus::Succeeded,
    JobStatus::Failed,
    JobStatus::Cancelled,
];

/// Counts the jobs the store holds (finished ones up to the retention limit).
pub fn count_jobs(service: &JobService) -> JobCounts {
    let mut counts = [0u64; 5];
    let mut cursor = None;
    // A store error leaves the counts partial until the next scrape.
    while let Ok(page) = service.list_jobs(&Caller::Open, None, cursor, COUNT_PAGE) {
        for job in &page.items {
            if let Some(i) = STATES.iter().position(|s| *s == job.run.status) {
                counts[i] += 1;
            }
        }
        match page.next_cursor.and_then(|c| c.parse::<u64>().ok()) {
            Some(next) if !page.items.is_empty() => cursor = Some(next),
            _ => break,
        }
    }
    JobCounts {
        by_state: STATES.iter().map(|s| s.as_str()).zip(counts).collect(),
    }
}

impl Metrics {
    fn run_ended(&self, kind: &'static str, run: &RunInfo, evaluations: u64) {
        self.finished
            .get_or_create(&StateLabels {
                kind,
                state: run.status.as_str(),
            })
            .inc();
        if let Some(seconds) = run_seconds(run) {
            self.run_duration
                .get_or_create(&KindLabels { kind })
                .observe(seconds);
        }
        if evaluations > 0 {
            self.run_evaluations
                .get_or_create(&KindLabels { kind })
                .observe(evaluations as f64);
        }
    }
}

impl JobEvents for Metrics {
    fn job_finished(&self, job: &Job) {
        let evaluations = job.progress.map_or(0, |p| p.evaluations);
        self.run_ended("job", &job.run, evaluations);
    }

    fn study_finished(&self, study: &Study) {
        let evaluations = study.result.as_ref().map_or(0.0, |r| {
            r.algorithms
                .iter()
                .map(|a| a.mean_evaluations * a.runs as f64)
                .sum::<f64>()
        });
        self.run_ended("study", &study.run, evaluations.round() as u64);
    }
}

/// Seconds from start to end of a finished run (none if it never started).
fn run_seconds(run: &RunInfo) -> Option<f64> {
    let started = run.timestamps.started_at?.unix_ms();
    let finished = run.timestamps.finished_at?.unix_ms();
    Some((finished - started).max(0) as f64 / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::run_seconds;
    use crate::jobs::TerrainId;
    use crate::jobs::{JobStatus, RunInfo};

    #[test]
    fn a_run_lasts_from_its_start_to_its_end() {
        let mut run = RunInfo::queued(None, "paper-s1".into(), TerrainId::builtin("paper"));
        assert_eq!(run_seconds(&run), None);
        run.timestamps.started_at = "2026-06-09T10:13:20.250Z".parse().ok();
        run.timestamps.finished_at = "2026-06-09T10:15:00.000Z".parse().ok();
        assert_eq!(run_seconds(&run), Some(99.75));
        run.finish(JobStatus::Succeeded);
        run.timestamps.started_at = None;
        assert_eq!(run_seconds(&run), None, "never started");
    }
}
