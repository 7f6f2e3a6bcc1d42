//! `GET /v1/studies/{id}/events`: a study's server-sent events.
//!
//! A study's runs run on any replica, so its stream reads the store (every
//! [`STORE_POLL`]): a `status` event when the study's status changes, and a
//! `progress` event (runs finished, best cost per algorithm) whenever
//! another run has finished. Like a job's, every event's `id:` says what
//! the client has seen once it has the event ([`Seen`]:
//! `{status}[-{completed runs}]`), and a reconnect with `Last-Event-ID` gets
//! only what is newer.

use super::auth::Authenticated;
use super::error::{ApiResult, Problem};
use super::event_stream;
use super::extract::IdPath;
use super::types::{AlgorithmProgress, StudyEventName, StudyEventStream, StudyProgressEvent};
use super::AppState;
use crate::jobs::{Caller, Job, JobStatus, Study, StudyId, StudyView};
use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::Event;
use axum::response::Response;
use std::fmt;
use std::str::FromStr;
use std::time::Duration;
use tokio::sync::mpsc;

/// How often a study's stream reads the store: at most two progress
/// events a second, however fast runs finish.
const STORE_POLL: Duration = Duration::from_millis(500);

/// What a client has seen of a study: the status of its last status event
/// and, once a progress event followed, how many runs had finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Seen {
    status: JobStatus,
    completed: Option<usize>,
}

impl Seen {
    /// Whether a progress event with `completed` finished runs is news: the
    /// first of a running or finished study's, or one with more runs done.
    fn lacks(&self, completed: usize) -> bool {
        self.status != JobStatus::Queued && self.completed.is_none_or(|seen| completed > seen)
    }
}

impl fmt::Display for Seen {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.status.as_str())?;
        match self.completed {
            Some(n) => write!(f, "-{n}"),
            None => Ok(()),
        }
    }
}

impl FromStr for Seen {
    type Err = ();

    fn from_str(s: &str) -> Result<Seen, ()> {
        let (status, completed) = match s.split_once('-') {
            Some((status, n)) => (status, Some(n.parse().map_err(|_| ())?)),
            None => (s, None),
        };
        let status = JobStatus::from_name(status).ok_or(())?;
        Ok(Seen { status, completed })
    }
}

/// Where a study's runs stand: per algorithm, in table order.
fn progress_of(study: &Study, runs: &[Job]) -> StudyProgressEvent {
    let per_algorithm = study.progress.total_runs / study.algorithms.len().max(1);
    let algorithms = study
        .algorithms
        .iter()
        .enumerate()
        .map(|(index, name)| {
            let own = runs
                .iter()
                .filter(|job| job.study_run.is_some_and(|run| run.algorithm == index));
            let mut completed_runs = 0;
            let mut best_cost: Option<f64> = None;
            for job in own {
                // As the study's own `progress` counts them.
                if job.run.status == JobStatus::Succeeded {
                    completed_runs += 1;
                }
                let cost = job.progress.map(|p| p.best_cost).filter(|c| c.is_finite());
                if let Some(cost) = cost {
                    best_cost = Some(best_cost.map_or(cost, |best| best.min(cost)));
                }
            }
            AlgorithmProgress {
                algorithm: name.clone(),
                completed_runs,
                runs: per_algorithm,
                best_cost,
            }
        })
        .collect::<Vec<_>>();
    StudyProgressEvent {
        completed_runs: algorithms.iter().map(|a| a.completed_runs).sum(),
        total_runs: study.progress.total_runs,
        algorithms,
    }
}

/// The client gave up on the stream.
struct Gone;

/// The sending end of one stream and what its client has seen.
struct EventSink {
    tx: mpsc::Sender<Event>,
    seen: Option<Seen>,
}

impl EventSink {
    async fn send(
        &mut self,
        name: StudyEventName,
        data: impl serde::Serialize,
        seen: Seen,
    ) -> Result<(), Gone> {
        let event = event_stream::event(name.as_str(), &seen, data);
        self.seen = Some(seen);
        self.tx.send(event).await.map_err(|_| Gone)
    }

    async fn status(&mut self, study: &Study) -> Result<(), Gone> {
        if self
            .seen
            .is_some_and(|seen| seen.status == study.run.status)
        {
            return Ok(());
        }
        let seen = Seen {
            status: study.run.status,
            completed: None,
        };
        self.send(
            StudyEventName::Status,
            StudyView::from(study.summary()),
            seen,
        )
        .await
    }

    async fn progress(&mut self, progress: StudyProgressEvent) -> Result<(), Gone> {
        let Some(seen) = self.seen else {
            return Ok(());
        };
        if !seen.lacks(progress.completed_runs) {
            return Ok(());
        }
        let seen = Seen {
            completed: Some(progress.completed_runs),
            ..seen
        };
        self.send(StudyEventName::Progress, progress, seen).await
    }
}

/// Follows study `id` until it ends, the client goes, or it is forgotten.
async fn stream_study(
    state: AppState,
    caller: Caller,
    id: StudyId,
    mut sink: EventSink,
) -> Result<(), Gone> {
    loop {
        // A client gone between events is noticed here, not only at the
        // next send, so no stream outlives its connection by more than a poll.
        if sink.tx.is_closed() {
            return Err(Gone);
        }
        let asker = caller.clone();
        let Ok((study, runs)) = state
            .blocking(move |state| state.service.study_with_runs(&asker, id))
            .await
        else {
            // Forgotten meanwhile, or the store failed: end the stream.
            return Ok(());
        };
        let progress = progress_of(&study, &runs);
        if study.run.status.is_finished() {
            // The last runs' progress goes before the final status.
            if sink
                .seen
                .is_some_and(|seen| seen.status == JobStatus::Running)
            {
                sink.progress(progress).await?;
            }
            return sink.status(&study).await;
        }
        sink.status(&study).await?;
        sink.progress(progress).await?;
        tokio::select! {
            _ = sink.tx.closed() => return Err(Gone),
            _ = tokio::time::sleep(STORE_POLL) => {}
        }
    }
}

/// Server-sent events of a study.
///
/// `status` events (the study without its table) when the status changes,
/// and `progress` events (runs finished, and per algorithm its finished
/// runs and the lowest best cost its runs have reached) when more runs
/// have finished, at most two a second; the stream ends after the `status`
/// event of the final status. Every event has an `id`; a client that
/// reconnects with `Last-Event-ID` gets only newer events (an id this API
/// did not send is ignored). The header is not listed as a parameter:
/// browsers send it on their own.
#[utoipa::path(
    get, path = "/v1/studies/{id}/events", tag = "studies",
    params(("id" = String, Path, description = "Study id", example = "study-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a52")),
    responses(
        (status = 200, description = "An event stream: `status` and `progress` events", content_type = "text/event-stream", body = StudyEventStream,
         headers(("X-Accel-Buffering" = String, description = "`no`: proxies must pass events on at once"))),
        (status = 404, description = "No such study (never submitted, or removed after the retention)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn study_events(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<StudyId>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let seen = event_stream::last_event_id::<Seen>(&headers);
    // A 404 before the stream starts, not an empty stream.
    let asker = caller.clone();
    state
        .blocking(move |state| state.service.study(&asker, id))
        .await?;
    let (tx, rx) = mpsc::channel::<Event>(event_stream::CHANNEL_CAPACITY);
    tokio::spawn(stream_study(state, caller, id, EventSink { tx, seen }));
    Ok(event_stream::response(rx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_id_reads_back_as_what_it_says() {
        for text in [
            "queued",
            "running",
            "running-12",
            "succeeded-40",
            "cancelled",
        ] {
            let seen: Seen = text.parse().expect(text);
            assert_eq!(seen.to_string(), text);
        }
        for bad in [
            "",
            "1-running",
            "running-",
            "running-x",
            "running-1-2",
            "walking",
        ] {
            assert!(bad.parse::<Seen>().is_err(), "{bad}");
        }
    }

    #[test]
    fn only_more_finished_runs_are_news() {
        let seen = |s: &str| s.parse::<Seen>().expect(s);
        assert!(seen("running").lacks(0));
        assert!(!seen("running-3").lacks(3));
        assert!(seen("running-3").lacks(4));
        assert!(!seen("queued").lacks(4));
        assert!(seen("succeeded").lacks(40));
    }
}
