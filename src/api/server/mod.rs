//! The accept loop in place of `axum::serve`, for what it cannot do: a
//! header-read timeout, an idle keep-alive timeout ([`activity`]), a cap on
//! open connections, and problem+json for hyper's own protocol errors
//! ([`protocol_errors`]). HTTP/1.1 only, as `axum::serve` was here.
//! Graceful shutdown stays as it was: the listener closes, idle connections
//! close at once, busy ones finish their requests.
//!
//! The cap is a semaphore taken *before* `accept`: at the cap, new clients
//! wait in the kernel's listen backlog (and time out there) instead of
//! costing a socket, a task and buffers each.

pub mod activity;
pub mod protocol_errors;

use activity::{Activity, Tracked};
use axum::body::Body;
use axum::extract::Request;
use axum::Router;
use hyper::body::Incoming;
use hyper::server::conn::http1;
use hyper_util::rt::TokioIo;
use protocol_errors::ProblemAnswers;
use std::convert::Infallible;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, OwnedSemaphorePermit, Semaphore};
use tower::Service;

/// How long connections may take and how many may be open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConnectionLimits {
    /// For a whole request head, from the accept or from the first byte
    /// of a keep-alive request.
    pub header_read_timeout: Duration,
    /// Between the end of a response and the next request.
    pub idle_timeout: Duration,
    /// Connections served at once.
    pub max_connections: u32,
}

impl ConnectionLimits {
    pub fn from_config(config: &crate::config::Config) -> Self {
        ConnectionLimits {
            header_read_timeout: Duration::from_secs(config.server.header_read_timeout_seconds),
            idle_timeout: Duration::from_secs(config.server.idle_timeout_seconds),
            max_connections: config.server.max_connections.max(1),
        }
    }
}

/// Serves `app` on `listener` until `shutdown` completes, then closes the
/// listener, asks every connection to close after its current request and
/// returns once all have.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let permits = Arc::new(Semaphore::new(limits.max_connections as usize));
    let (stop, stopping) = watch::channel(false);
    // No hyper timer: hyper's header-read timeout would also cut idle
    // keep-alive connections (see `activity`).
    let builder = Arc::new(http1::Builder::new());
    tokio::pin!(shutdown);
    loop {
        let permit = tokio::select! {
            permit = Arc::clone(&permits).acquire_owned() => match permit {
                Ok(permit) => permit,
                Err(_) => break, // never closed
            },
            () = &mut shutdown => break,
        };
        let (stream, _) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                Err(e) => {
                    accept_failed(e).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let _ = stream.set_nodelay(true);
        tokio::spawn(connection(
            stream,
            app.clone(),
            Arc::clone(&builder),
            limits,
            stopping.clone(),
            permit,
        ));
    }
    drop(listener);
    let _ = stop.send(true);
    // Every connection holds a permit until it has closed.
    let _ = permits.acquire_many(limits.max_connections).await;
    Ok(())
}

/// Per-connection errors (reset before accept) are the client's business;
/// others (out of file descriptors) get a pause, as `axum::serve` does.
async fn accept_failed(e: std::io::Error) {
    use std::io::ErrorKind::*;
    if !matches!(
        e.kind(),
        ConnectionRefused | ConnectionAborted | ConnectionReset
    ) {
        tracing::error!(error = %e, "accept failed; retrying in 1 s");
        tokio::time::sleep(Duration::from_secs(1)).await;
    }
}

/// Serves one connection until it closes, times out, or has finished its
/// requests after shutdown began.
async fn connection(
    stream: TcpStream,
    app: Router,
    builder: Arc<http1::Builder>,
    limits: ConnectionLimits,
    mut stopping: watch::Receiver<bool>,
    _permit: OwnedSemaphorePermit,
) {
    let (activity, phase) = Activity::accepted();
    let io = TokioIo::new(activity::Watched::new(
        ProblemAnswers::new(stream),
        activity.clone(),
    ));
    let service = hyper::service::service_fn(move |request: Request<Incoming>| {
        let guard = activity.request_started();
        let mut app = app.clone();
        async move {
            // Router is always ready and never fails.
            let response = match app.call(request.map(Body::new)).await {
                Ok(response) => response,
                Err(never) => match never {},
            };
            Ok::<_, Infallible>(response.map(|body| Tracked::new(body, guard)))
        }
    });
    let conn = builder.serve_connection(io, service);
    tokio::pin!(conn);
    let expired = activity::expiry(phase, limits.header_read_timeout, limits.idle_timeout);
    tokio::pin!(expired);
    let mut closing = false;
    loop {
        if !closing && *stopping.borrow_and_update() {
            closing = true;
            conn.as_mut().graceful_shutdown();
        }
        tokio::select! {
            served = conn.as_mut() => {
                if let Err(e) = served {
                    tracing::debug!(error = %e, "connection ended with an error");
                }
                return;
            }
            why = &mut expired => {
                // Dropping the connection closes the socket.
                tracing::debug!(?why, "connection timed out");
                return;
            }
            changed = stopping.changed(), if !closing => {
                if changed.is_err() {
                    closing = true;
                    conn.as_mut().graceful_shutdown();
                }
            }
        }
    }
}
