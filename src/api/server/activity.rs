//! What one connection is doing, so that its two timeouts can be told
//! apart: the header-read timeout runs while a request head is owed, the
//! idle timeout while a keep-alive connection waits between requests, and
//! neither while a request is being served (job deadlines, the body limit
//! and SSE keep-alives bound those).
//!
//! hyper's own `header_read_timeout` cannot do this: its timer also runs
//! while a keep-alive connection idles, so the idle timeout could never be
//! longer than the header-read timeout.

use http_body::{Body, Frame, SizeHint};
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::sync::watch;
// tokio's clock, so that tests can pause it.
use tokio::time::Instant;

/// The phase of a connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// A request head is owed since then: the connection was accepted, or
    /// the first bytes of the next keep-alive request arrived.
    Head(Instant),
    /// This many requests are being served (hyper serves one at a time;
    /// counted so that an overlap can never end the phase early).
    Busy(usize),
    /// Waiting for the next request since then.
    Idle(Instant),
}

/// Why a connection was cut.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expired {
    HeaderRead,
    Idle,
}

/// The connection's phase, shared by its reads, its requests and its watchdog.
#[derive(Clone)]
pub struct Activity(watch::Sender<Phase>);

impl Activity {
    /// A connection accepted now: it owes a request head.
    pub fn accepted() -> (Activity, watch::Receiver<Phase>) {
        let (tx, rx) = watch::channel(Phase::Head(Instant::now()));
        (Activity(tx), rx)
    }

    /// Bytes arrived: an idle connection now owes a request head.
    fn bytes_arrived(&self) {
        self.0.send_if_modified(|phase| match phase {
            Phase::Idle(_) => {
                *phase = Phase::Head(Instant::now());
                true
            }
            _ => false,
        });
    }

    /// A request was read; the connection is busy until the guard (held by
    /// the response body) is dropped.
    pub fn request_started(&self) -> RequestGuard {
        self.0.send_modify(|phase| {
            *phase = match *phase {
                Phase::Busy(n) => Phase::Busy(n + 1),
                _ => Phase::Busy(1),
            }
        });
        RequestGuard(self.clone())
    }
}

/// Held until a response has been sent (or abandoned).
pub struct RequestGuard(Activity);

impl Drop for RequestGuard {
    fn drop(&mut self) {
        self.0 .0.send_modify(|phase| {
            if let Phase::Busy(n) = *phase {
                *phase = if n > 1 {
                    Phase::Busy(n - 1)
                } else {
                    Phase::Idle(Instant::now())
                };
            }
        });
    }
}

/// Completes when the connection has owed a head for `header_read` or
/// idled for `idle`; never while it is busy.
pub async fn expiry(
    mut phase: watch::Receiver<Phase>,
    header_read: Duration,
    idle: Duration,
) -> Expired {
    loop {
        let deadline = match *phase.borrow_and_update() {
            Phase::Head(since) => Some((since + header_read, Expired::HeaderRead)),
            Phase::Idle(since) => Some((since + idle, Expired::Idle)),
            Phase::Busy(_) => None,
        };
        let changed = async {
            if phase.changed().await.is_err() {
                // Every sender is gone with the connection: nothing changes.
                std::future::pending::<()>().await;
            }
        };
        match deadline {
            Some((at, why)) => {
                tokio::select! {
                    // A change that raced the deadline wins.
                    biased;
                    () = changed => {}
                    () = tokio::time::sleep_until(at) => return why,
                }
            }
            None => changed.await,
        }
    }
}

/// The socket, telling [`Activity`] when bytes arrive.
pub struct Watched<IO> {
    io: IO,
    activity: Activity,
}

impl<IO> Watched<IO> {
    pub fn new(io: IO, activity: Activity) -> Self {
        Watched { io, activity }
    }
}

impl<IO: AsyncRead + Unpin> AsyncRead for Watched<IO> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let before = buf.filled().len();
        let polled = Pin::new(&mut self.io).poll_read(cx, buf);
        if matches!(polled, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.activity.bytes_arrived();
        }
        polled
    }
}

impl<IO: AsyncWrite + Unpin> AsyncWrite for Watched<IO> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.io).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.io).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.io).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.io).poll_shutdown(cx)
    }
}

/// A response body that keeps its request's [`RequestGuard`] until hyper
/// has sent it and drops it.
pub struct Tracked<B> {
    body: B,
    _guard: RequestGuard,
}

impl<B> Tracked<B> {
    pub fn new(body: B, guard: RequestGuard) -> Self {
        Tracked {
            body,
            _guard: guard,
        }
    }
}

impl<B: Body + Unpin> Body for Tracked<B> {
    type Data = B::Data;
    type Error = B::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.body.size_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: Duration = Duration::from_millis(300);
    const IDLE: Duration = Duration::from_millis(600);

    #[tokio::test(start_paused = true)]
    async fn a_silent_new_connection_expires_after_the_header_read_timeout() {
        let (_activity, phase) = Activity::accepted();
        let start = tokio::time::Instant::now();
        assert_eq!(expiry(phase, HEAD, IDLE).await, Expired::HeaderRead);
        assert_eq!(start.elapsed(), HEAD);
    }

    #[tokio::test(start_paused = true)]
    async fn a_busy_connection_never_expires_and_idles_after_its_response() {
        let (activity, phase) = Activity::accepted();
        let guard = activity.request_started();
        let watchdog = tokio::spawn(expiry(phase, HEAD, IDLE));
        tokio::time::sleep(Duration::from_secs(3600)).await;
        assert!(!watchdog.is_finished());
        let done = tokio::time::Instant::now();
        drop(guard);
        assert_eq!(watchdog.await.ok(), Some(Expired::Idle));
        assert_eq!(done.elapsed(), IDLE);
    }

    #[tokio::test(start_paused = true)]
    async fn bytes_on_an_idle_connection_start_the_header_read_timeout() {
        let (activity, phase) = Activity::accepted();
        drop(activity.request_started());
        let watchdog = tokio::spawn(expiry(phase, HEAD, IDLE));
        tokio::time::sleep(IDLE / 2).await;
        let arrived = tokio::time::Instant::now();
        activity.bytes_arrived();
        assert_eq!(watchdog.await.ok(), Some(Expired::HeaderRead));
        assert_eq!(arrived.elapsed(), HEAD);
    }

    #[tokio::test(start_paused = true)]
    async fn two_requests_in_flight_keep_it_busy_until_both_end() {
        let (activity, phase) = Activity::accepted();
        let (a, b) = (activity.request_started(), activity.request_started());
        drop(a);
        assert_eq!(*phase.borrow(), Phase::Busy(1));
        drop(b);
        assert!(matches!(*phase.borrow(), Phase::Idle(_)));
    }
}
