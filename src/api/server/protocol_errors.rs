//! hyper answers a request it cannot parse (bad request line or header:
//! 400; more than 100 headers or a head over its buffer: 431; URI too
//! long: 414) by itself, before any service sees it, with an empty body
//! and no request id: hyper 1.x has no hook for that response
//! (`proto/h1/role.rs`, `Server::on_error`). So the socket recognises that
//! exact response on its way out and sends a problem+json with an
//! `x-request-id` in its place.
//!
//! The match is narrow: a whole write that is a 400, 414 or 431 head whose
//! only headers are `connection: close`, `content-length: 0` and `date`.
//! Every response of the app carries `x-request-id` (and a problem body),
//! so none of them can look like it.

use super::super::error::ApiError;
use axum::http::StatusCode;
use std::io::IoSlice;
use std::pin::Pin;
use std::task::{ready, Context, Poll};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// The socket, replacing hyper's bare protocol-error answers.
pub struct ProblemAnswers<IO> {
    io: IO,
    /// A replacement being written, and how many bytes of hyper's write it stands for.
    pending: Option<Pending>,
}

struct Pending {
    bytes: Vec<u8>,
    written: usize,
    claimed: usize,
}

impl<IO> ProblemAnswers<IO> {
    pub fn new(io: IO) -> Self {
        ProblemAnswers { io, pending: None }
    }
}

impl<IO: AsyncWrite + Unpin> ProblemAnswers<IO> {
    /// Writes the rest of the replacement; then reports hyper's write as done.
    fn poll_pending(&mut self, cx: &mut Context<'_>) -> Poll<std::io::Result<Option<usize>>> {
        while let Some(p) = &mut self.pending {
            if p.written == p.bytes.len() {
                let claimed = p.claimed;
                self.pending = None;
                return Poll::Ready(Ok(Some(claimed)));
            }
            let n = ready!(Pin::new(&mut self.io).poll_write(cx, &p.bytes[p.written..]))?;
            if n == 0 {
                return Poll::Ready(Err(std::io::ErrorKind::WriteZero.into()));
            }
            p.written += n;
        }
        Poll::Ready(Ok(None))
    }

    fn start_replacing(&mut self, head: &[u8]) -> bool {
        match replacement(head) {
            Some(bytes) => {
                self.pending = Some(Pending {
                    bytes,
                    written: 0,
                    claimed: head.len(),
                });
                true
            }
            None => false,
        }
    }
}

impl<IO: AsyncRead + Unpin> AsyncRead for ProblemAnswers<IO> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.io).poll_read(cx, buf)
    }
}

impl<IO: AsyncWrite + Unpin> AsyncWrite for ProblemAnswers<IO> {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        let this = self.get_mut();
        if this.pending.is_none() && !this.start_replacing(buf) {
            return Pin::new(&mut this.io).poll_write(cx, buf);
        }
        // hyper repeats the same write after Pending; it is answered once
        // the whole replacement is out.
        match ready!(this.poll_pending(cx))? {
            Some(claimed) => Poll::Ready(Ok(claimed.min(buf.len()))),
            None => Poll::Ready(Ok(0)),
        }
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        let this = self.get_mut();
        let mut parts = bufs.iter().filter(|b| !b.is_empty());
        let only = match (parts.next(), parts.next()) {
            (Some(first), None) => Some(&**first),
            _ => None,
        };
        if this.pending.is_none() && !only.is_some_and(|head| this.start_replacing(head)) {
            return Pin::new(&mut this.io).poll_write_vectored(cx, bufs);
        }
        let total: usize = bufs.iter().map(|b| b.len()).sum();
        match ready!(this.poll_pending(cx))? {
            Some(claimed) => Poll::Ready(Ok(claimed.min(total))),
            None => Poll::Ready(Ok(0)),
        }
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        let this = self.get_mut();
        ready!(this.poll_pending(cx))?;
        Pin::new(&mut this.io).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        let this = self.get_mut();
        ready!(this.poll_pending(cx))?;
        Pin::new(&mut this.io).poll_shutdown(cx)
    }
}

/// The status of hyper's own answer to an unparsable request, if `bytes`
/// is exactly such an answer.
fn hyper_error_status(bytes: &[u8]) -> Option<(StatusCode, &str)> {
    let text = std::str::from_utf8(bytes).ok()?;
    let head = text.strip_suffix("\r\n\r\n")?;
    let mut lines = head.split("\r\n");
    let status_line = lines.next()?;
    let code = status_line.strip_prefix("HTTP/1.1 ")?.get(..3)?;
    let status = match code {
        "400" => StatusCode::BAD_REQUEST,
        "414" => StatusCode::URI_TOO_LONG,
        "431" => StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
        _ => return None,
    };
    let (mut close, mut empty, mut date) = (false, false, None);
    for line in lines {
        let (name, value) = line.split_once(": ")?;
        match (name, value) {
            ("connection", "close") if !close => close = true,
            ("content-length", "0") if !empty => empty = true,
            ("date", value) if date.is_none() => date = Some(value),
            _ => return None,
        }
    }
    (close && empty).then_some((status, date.unwrap_or("")))
}

/// The problem response standing in for hyper's bare one.
fn replacement(bytes: &[u8]) -> Option<Vec<u8>> {
    let (status, date) = hyper_error_status(bytes)?;
    let detail = match status {
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => {
            "the request head is too large: more than 100 header fields, or more bytes than \
             the server buffers for a head"
        }
        StatusCode::URI_TOO_LONG => "the request target (URI) is too long",
        _ => "the request is not valid HTTP/1.1: its request line or a header field is malformed",
    };
    let slug = match status {
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => "header-fields-too-large",
        StatusCode::URI_TOO_LONG => "uri-too-long",
        _ => "bad-request",
    };
    let title = status.canonical_reason().unwrap_or("Bad request");
    let problem = ApiError::new(status, slug, title, detail);
    let body = serde_json::to_vec(&*problem.0).ok()?;
    let id = uuid::Uuid::new_v4();
    tracing::info!(request_id = %id, status = status.as_u16(), "refused an unparsable request");
    let mut out = format!(
        "HTTP/1.1 {} {title}\r\ncontent-type: {}\r\nx-request-id: {id}\r\ncontent-length: {}\r\nconnection: close\r\n",
        status.as_u16(),
        super::super::error::PROBLEM_JSON,
        body.len()
    );
    if !date.is_empty() {
        out.push_str(&format!("date: {date}\r\n"));
    }
    out.push_str("\r\n");
    let mut out = out.into_bytes();
    out.extend_from_slice(&body);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::io::AsyncWriteExt;

    const HYPER_400: &[u8] = b"HTTP/1.1 400 Bad Request\r\nconnection: close\r\ncontent-length: 0\r\ndate: Tue, 15 Dec 2026 10:48:57 GMT\r\n\r\n";

    #[test]
    fn only_hyper_s_own_answer_is_recognised() {
        assert_eq!(
            hyper_error_status(HYPER_400),
            Some((StatusCode::BAD_REQUEST, "Tue, 15 Dec 2026 10:48:57 GMT"))
        );
        let too_many = b"HTTP/1.1 431 Request Header Fields Too Large\r\nconnection: close\r\ncontent-length: 0\r\ndate: x\r\n\r\n";
        assert_eq!(
            hyper_error_status(too_many).map(|s| s.0),
            Some(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE)
        );
        // The app's own 400s carry a request id and a body.
        let ours = b"HTTP/1.1 400 Bad Request\r\ncontent-type: application/problem+json\r\nx-request-id: 1\r\ncontent-length: 2\r\n\r\n{}";
        assert_eq!(hyper_error_status(ours), None);
        let ours = b"HTTP/1.1 400 Bad Request\r\nconnection: close\r\ncontent-length: 0\r\nx-request-id: 1\r\n\r\n";
        assert_eq!(hyper_error_status(ours), None);
        assert_eq!(
            hyper_error_status(
                b"HTTP/1.1 200 OK\r\nconnection: close\r\ncontent-length: 0\r\n\r\n"
            ),
            None
        );
        assert_eq!(hyper_error_status(&HYPER_400[..HYPER_400.len() - 1]), None);
        assert_eq!(hyper_error_status(b"HTTP/1.1 400"), None);
    }

    #[tokio::test]
    async fn hyper_s_answer_goes_out_as_a_problem_and_other_bytes_unchanged() {
        let mut out = ProblemAnswers::new(Vec::new());
        out.write_all(HYPER_400).await.expect("write");
        out.flush().await.expect("flush");
        let text = String::from_utf8(out.io.clone()).expect("utf-8");
        let (head, body) = text.split_once("\r\n\r\n").expect("head");
        assert!(head.starts_with("HTTP/1.1 400 Bad Request\r\n"), "{head}");
        assert!(head.contains("content-type: application/problem+json\r\n"));
        assert!(head.contains("\r\nx-request-id: "));
        assert!(head.contains("\r\ndate: Tue, 15 Dec 2026 10:48:57 GMT"));
        assert!(head.contains(&format!("content-length: {}\r\n", body.len())));
        let problem: serde_json::Value = serde_json::from_str(body).expect("json");
        assert_eq!(problem["status"], 400);
        assert_eq!(problem["type"], "urn:ridgeline:problem:bad-request");

        let mut out = ProblemAnswers::new(Vec::new());
        out.write_all(b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n")
            .await
            .expect("write");
        assert_eq!(out.io, b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n");
    }
}
