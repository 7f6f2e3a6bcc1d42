//! What job and study event streams share: the response around a channel
//! of events, with keep-alive comments and the header that tells
//! nginx-style gateways not to buffer it.

use axum::http::{HeaderName, HeaderValue};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use std::convert::Infallible;
use tokio::sync::mpsc;

/// Events a stream's producer may get ahead of a slow client.
pub const CHANNEL_CAPACITY: usize = 16;

/// The `text/event-stream` response sending what arrives on `rx` until its
/// producer drops the sender.
pub fn response(rx: mpsc::Receiver<Event>) -> Response {
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv()
            .await
            .map(|event| (Ok::<_, Infallible>(event), rx))
    });
    let mut response = Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response();
    // nginx-style gateways buffer responses unless told not to.
    response.headers_mut().insert(
        HeaderName::from_static("x-accel-buffering"),
        HeaderValue::from_static("no"),
    );
    response
}

/// An event named `name` with id `id` and `data` as JSON (the event alone
/// if its data cannot be written).
pub fn event(name: &str, id: &impl std::fmt::Display, data: impl serde::Serialize) -> Event {
    let event = Event::default().event(name).id(id.to_string());
    event.clone().json_data(data).unwrap_or(event)
}

/// The `Last-Event-ID` a reconnecting client sent, read as `T`; an id this
/// API did not send (another server's, a proxy's, none) is `None`.
pub fn last_event_id<T: std::str::FromStr>(headers: &axum::http::HeaderMap) -> Option<T> {
    headers
        .get("last-event-id")
        .and_then(|value| value.to_str().ok())
        .and_then(|value| value.parse::<T>().ok())
}
