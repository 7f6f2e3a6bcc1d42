//! Job and study metrics: counted when a run ends ([`JobEvents`]), and the
//! store's jobs by state counted when scraped.

use super::{KindLabels, Metrics, StateLabels};
use crate::jobs::{Caller, Job, JobEvents, JobService, JobStatus, RunInfo, Study};

/// Page size when counting the store's jobs.
const COUNT_PAGE: usize = 500;

/// The store's jobs by state, and the evaluations running jobs have used.
pub struct JobCounts {
    pub by_state: Vec<(&'static str, u64)>,
    pub running_evaluations: u64,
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
    let mut running_evaluations = 0;
    let mut cursor = None;
    // A store error leaves the counts partial until the next scrape.
    while let Ok(page) = service.list_jobs(&Caller::Open, None, cursor, COUNT_PAGE) {
        for job in &page.items {
            if let Some(i) = STATES.iter().position(|s| *s == job.run.status) {
                counts[i] += 1;
            }
            if job.run.status == JobStatus::Running {
                running_evaluations += job.progress.map_or(0, |p| p.evaluations);
            }
        }
        match page.next_cursor.and_then(|c| c.parse::<u64>().ok()) {
            Some(next) if !page.items.is_empty() => cursor = Some(next),
            _ => break,
        }
    }
    JobCounts {
        by_state: STATES.iter().map(|s| s.as_str()).zip(counts).collect(),
        running_evaluations,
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
            self.evaluations.inc_by(evaluations);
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
    let started = unix_millis(run.timestamps.started_at.as_deref()?)?;
    let finished = unix_millis(run.timestamps.finished_at.as_deref()?)?;
    Some((finished - started).max(0) as f64 / 1000.0)
}

/// Milliseconds since the Unix epoch of `YYYY-MM-DDTHH:MM:SS[.mmm]Z`.
fn unix_millis(text: &str) -> Option<i64> {
    let b = text.as_bytes();
    let num = |range: std::ops::Range<usize>| -> Option<i64> {
        std::str::from_utf8(b.get(range)?).ok()?.parse().ok()
    };
    let (y, mo, d) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (h, mi, s) = (num(11..13)?, num(14..16)?, num(17..19)?);
    let millis = if b.get(19) == Some(&b'.') {
        num(20..23)?
    } else {
        0
    };
    let days = days_from_civil(y, mo, d);
    Some(((days * 86_400 + h * 3600 + mi * 60 + s) * 1000) + millis)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y.rem_euclid(400);
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

#[cfg(test)]
mod tests {
    use super::unix_millis;
    use crate::jobs::time::format_rfc3339;

    #[test]
    fn reads_the_stores_timestamps() {
        for (secs, millis) in [(0, 0), (951_782_400, 5), (1_781_000_000, 999)] {
            let text = format_rfc3339(secs, millis);
            assert_eq!(
                unix_millis(&text),
                Some(secs as i64 * 1000 + i64::from(millis)),
                "{text}"
            );
        }
        assert_eq!(unix_millis("2026-06-09T10:13:20Z"), Some(1_781_000_000_000));
        assert_eq!(unix_millis("garbage"), None);
    }
}
