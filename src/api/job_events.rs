//! `GET /v1/jobs/{id}/events`: a job's server-sent events.
//!
//! Events are snapshots, so a stream is resumable from what the client has
//! seen: every event's `id:` is the job's attempt, status and (for a
//! progress event) iteration once the client has it ([`Seen`]), and a
//! client that reconnects with `Last-Event-ID` gets only what is newer.

use super::auth::Authenticated;
use super::error::{ApiResult, Problem};
use super::event_stream;
use super::extract::IdPath;
use super::types::{JobEventName, JobEventStream};
use super::AppState;
use crate::jobs::{Caller, Job, JobId, JobProgress, JobStatus, JobView, LiveState};
use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::Event;
use axum::response::Response;
use std::fmt;
use std::str::FromStr;
use std::time::Duration;
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

/// How often an event stream reads the store for a job not running here.
const STORE_POLL: Duration = Duration::from_millis(500);

/// How often a stream looks whether its queued job has started here.
const LOCAL_POLL: Duration = Duration::from_millis(25);

/// Least time between two progress events: at most 10 a second (the last
/// one before a status change is always sent).
const PROGRESS_GAP: Duration = Duration::from_millis(100);

/// What a client has seen of a job: the attempt and status of its last
/// status event and, once a progress event followed, that event's
/// iteration. Written `{attempt}-{status}[-{iteration}]`, the events' id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Seen {
    attempts: u32,
    status: JobStatus,
    iteration: Option<usize>,
}

impl Seen {
    fn status_of(job: &Job) -> Seen {
        Seen {
            attempts: job.run.attempts,
            status: job.run.status,
            iteration: None,
        }
    }

    /// Whether `job` is in another attempt or status than this.
    fn is_behind(&self, job: &Job) -> bool {
        (self.attempts, self.status) != (job.run.attempts, job.run.status)
    }

    /// Whether `progress` is news: a running job's iteration not yet sent.
    fn lacks(&self, progress: &JobProgress) -> bool {
        self.status == JobStatus::Running && self.iteration.is_none_or(|i| progress.iteration > i)
    }
}

impl fmt::Display for Seen {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}-{}", self.attempts, self.status.as_str())?;
        match self.iteration {
            Some(i) => write!(f, "-{i}"),
            None => Ok(()),
        }
    }
}

impl FromStr for Seen {
    type Err = ();

    fn from_str(s: &str) -> Result<Seen, ()> {
        let mut parts = s.split('-');
        let attempts = parts.next().ok_or(())?.parse().map_err(|_| ())?;
        let status = JobStatus::from_name(parts.next().ok_or(())?).ok_or(())?;
        let iteration = parts.next().map(str::parse).transpose().map_err(|_| ())?;
        if parts.next().is_some() {
            return Err(());
        }
        Ok(Seen {
            attempts,
            status,
            iteration,
        })
    }
}

/// The client gave up on the stream.
struct Gone;

/// The sending end of one stream: what its client has seen, and the
/// progress held back by the throttle.
struct EventSink {
    tx: mpsc::Sender<Event>,
    seen: Option<Seen>,
    /// Progress not sent yet, and when it may be.
    held: Option<JobProgress>,
    next_progress: Instant,
}

impl EventSink {
    fn status(&self) -> Option<JobStatus> {
        self.seen.map(|s| s.status)
    }

    fn attempts(&self) -> Option<u32> {
        self.seen.map(|s| s.attempts)
    }

    async fn send(
        &mut self,
        name: JobEventName,
        data: impl serde::Serialize,
        seen: Seen,
    ) -> Result<(), Gone> {
        let event = event_stream::event(name.as_str(), &seen, data);
        self.seen = Some(seen);
        self.tx.send(event).await.map_err(|_| Gone)
    }

    /// A status event if `job` has moved on from what the client has seen
    /// (after any held progress of the status it leaves).
    async fn job(&mut self, job: &Job) -> Result<(), Gone> {
        if self.seen.is_some_and(|s| !s.is_behind(job)) {
            return Ok(());
        }
        self.flush().await?;
        self.send(
            JobEventName::Status,
            JobView::from(job.summary()),
            Seen::status_of(job),
        )
        .await
    }

    /// A progress event if `progress` is news, now or once the throttle
    /// allows.
    async fn progress(&mut self, progress: JobProgress) -> Result<(), Gone> {
        if !self.seen.is_some_and(|s| s.lacks(&progress)) {
            return Ok(());
        }
        self.held = Some(progress);
        if Instant::now() >= self.next_progress {
            self.flush().await?;
        }
        Ok(())
    }

    /// When the held progress is due, if there is one.
    fn due(&self) -> Option<Instant> {
        self.held.map(|_| self.next_progress)
    }

    /// Sends the held progress, if any.
    async fn flush(&mut self) -> Result<(), Gone> {
        let (Some(progress), Some(seen)) = (self.held.take(), self.seen) else {
            return Ok(());
        };
        if !seen.lacks(&progress) {
            return Ok(());
        }
        self.next_progress = Instant::now() + PROGRESS_GAP;
        let seen = Seen {
            iteration: Some(progress.iteration),
            ..seen
        };
        self.send(JobEventName::Progress, progress, seen).await
    }
}

/// Sends the events of a job running on this replica until its channel
/// closes or says it ended (the final status is then read from the store).
async fn follow_live(
    state: &AppState,
    caller: &Caller,
    id: JobId,
    mut updates: watch::Receiver<LiveState>,
    sink: &mut EventSink,
) -> Result<(), Gone> {
    loop {
        let changed = match sink.due() {
            Some(due) => match tokio::time::timeout_at(due, updates.changed()).await {
                Ok(changed) => changed,
                Err(_) => {
                    sink.flush().await?;
                    continue;
                }
            },
            None => updates.changed().await,
        };
        let live = *updates.borrow_and_update();
        if changed.is_err() || live.status.is_finished() {
            return sink.flush().await;
        }
        if sink.status() != Some(live.status) {
            let caller = caller.clone();
            if let Ok(job) = state
                .blocking(move |state| state.service.job(&caller, id))
                .await
            {
                sink.job(&job).await?;
            }
        }
        if let Some(progress) = live.progress {
            sink.progress(progress).await?;
        }
    }
}

/// Waits until an event stream should read the store again: after
/// [`STORE_POLL`], or as soon as a `queued` job starts on this replica, so
/// that its stream follows it live from its first iteration (a short job
/// would otherwise end unseen within one poll).
async fn next_store_read(state: &AppState, id: JobId, queued: bool) {
    let deadline = Instant::now() + STORE_POLL;
    while queued && Instant::now() < deadline {
        if state.service.subscribe(id).is_some() {
            return;
        }
        tokio::time::sleep(LOCAL_POLL).await;
    }
    tokio::time::sleep_until(deadline).await;
}

/// Follows job `id` (first read as `job`) until it ends or the client goes.
async fn stream_job(
    state: AppState,
    caller: Caller,
    id: JobId,
    job: Job,
    mut sink: EventSink,
) -> Result<(), Gone> {
    let mut job = job;
    loop {
        // A run's last progress goes before the status it ends in.
        if let Some(progress) = job
            .progress
            .filter(|_| sink.attempts() == Some(job.run.attempts))
        {
            sink.progress(progress).await?;
        }
        sink.job(&job).await?;
        if job.run.status.is_finished() {
            return Ok(());
        }
        if let Some(progress) = job.progress {
            sink.progress(progress).await?;
        }
        // Running here: follow it live until its channel says it ended,
        // then read its end from the store at once.
        if let Some(updates) = state.service.subscribe(id) {
            follow_live(&state, &caller, id, updates, &mut sink).await?;
        } else {
            // Queued, or running on another replica (which writes its
            // progress every heartbeat): read the store.
            next_store_read(&state, id, sink.status() == Some(JobStatus::Queued)).await;
        }
        let asker = caller.clone();
        job = match state
            .blocking(move |state| state.service.job(&asker, id))
            .await
        {
            Ok(job) => job,
            // Forgotten meanwhile, or the store failed: end the stream.
            Err(_) => return Ok(()),
        };
    }
}

/// Server-sent events of a job.
///
/// `status` events (the job without its result) when the status changes,
/// `progress` events (iteration, evaluations, best cost) as iterations
/// complete, at most 10 a second (intermediate ones are skipped, the last
/// one of a run is sent); the stream ends after the `status` event of the
/// final status. Every event has an `id`; a client that reconnects with
/// `Last-Event-ID` (as browsers' `EventSource` does) gets only the events
/// newer than that one, so a finished job's stream is then empty (an id
/// this API did not send is ignored). The header is not listed as a
/// parameter: browsers send it on their own, whatever the document says.
#[utoipa::path(
    get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(("id" = String, Path, description = "Job id", example = "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51")),
    responses(
        (status = 200, description = "An event stream (text, not JSON) of `status` events, whose \
                                      `data:` line is the job without its result (a `Job`), and \
                                      `progress` events, whose `data:` is a `JobProgress`; each \
                                      event's `id:` (`{attempt}-{status}[-{iteration}]`) resumes \
                                      the stream when sent back as `Last-Event-ID`",
         content_type = "text/event-stream", body = JobEventStream,
         headers(("X-Accel-Buffering" = String, description = "`no`: proxies must pass events on at once"))),
        (status = 404, description = "No such job (never submitted, or removed after the retention)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn job_events(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<JobId>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    // An id this API did not send (another server's, or none) resumes
    // nothing: the stream starts from the job's current status.
    let seen = event_stream::last_event_id::<Seen>(&headers);
    let asker = caller.clone();
    let job = state
        .blocking(move |state| state.service.job(&asker, id))
        .await?;
    let (tx, rx) = mpsc::channel::<Event>(event_stream::CHANNEL_CAPACITY);
    let sink = EventSink {
        tx,
        seen,
        held: None,
        next_progress: Instant::now(),
    };
    tokio::spawn(stream_job(state, caller, id, job, sink));
    Ok(event_stream::response(rx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_id_reads_back_as_what_it_says() {
        for text in ["1-running-153", "0-queued", "2-succeeded", "3-cancelled-0"] {
            let seen: Seen = text.parse().expect(text);
            assert_eq!(seen.to_string(), text);
        }
        let seen: Seen = "1-running-153".parse().expect("id");
        assert_eq!(
            seen,
            Seen {
                attempts: 1,
                status: JobStatus::Running,
                iteration: Some(153)
            }
        );
        for bad in [
            "",
            "running",
            "1-walking",
            "1-running-x",
            "1-running-1-2",
            "-1-queued",
            "1--running",
        ] {
            assert!(bad.parse::<Seen>().is_err(), "{bad}");
        }
    }

    #[test]
    fn only_a_running_jobs_later_iterations_are_news() {
        let progress = |iteration| JobProgress {
            iteration,
            max_iterations: 10,
            evaluations: 0,
            best_cost: 1.0,
        };
        let running: Seen = "1-running".parse().expect("id");
        assert!(running.lacks(&progress(0)));
        let at_5: Seen = "1-running-5".parse().expect("id");
        assert!(!at_5.lacks(&progress(5)));
        assert!(at_5.lacks(&progress(6)));
        let queued: Seen = "1-queued".parse().expect("id");
        assert!(!queued.lacks(&progress(6)));
    }
}
