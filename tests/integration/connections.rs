//! The HTTP edge over raw sockets: the idle keep-alive timeout, the
//! header-read timeout (slowloris), the connection cap, 413 before
//! `100 Continue`, and problem+json for requests hyper cannot parse.

use crate::support::server::{small_config, start, Server};
use ridgeline::config::Config;
use serde_json::Value;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Short timeouts, so that each test takes a few seconds.
fn edge_config() -> Config {
    let mut config = small_config();
    config.server.header_read_timeout_seconds = 1;
    config.server.idle_timeout_seconds = 3;
    config.limits.max_body_bytes = 4096;
    config
}

async fn connect(server: &Server) -> TcpStream {
    let addr = server.base.trim_start_matches("http://");
    TcpStream::connect(addr).await.expect("connect")
}

/// Reads one response head (through the blank line) and returns it with
/// whatever body bytes came along.
async fn read_head(stream: &mut TcpStream) -> (String, Vec<u8>) {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&buf[..end + 4]).to_string();
            return (head, buf[end + 4..].to_vec());
        }
        let n = tokio::time::timeout(Duration::from_secs(10), stream.read(&mut chunk))
            .await
            .expect("a response within 10 s")
            .expect("read");
        assert!(
            n > 0,
            "closed before a response head: {:?}",
            String::from_utf8_lossy(&buf)
        );
        buf.extend_from_slice(&chunk[..n]);
    }
}

fn header<'a>(head: &'a str, name: &str) -> Option<&'a str> {
    head.split("\r\n").find_map(|line| {
        let (n, v) = line.split_once(':')?;
        n.eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// Reads a whole response with a `content-length` body.
async fn read_response(stream: &mut TcpStream) -> (String, Vec<u8>) {
    let (head, mut body) = read_head(stream).await;
    let length: usize = header(&head, "content-length")
        .and_then(|v| v.parse().ok())
        .expect("content-length");
    let mut chunk = [0u8; 4096];
    while body.len() < length {
        let n = stream.read(&mut chunk).await.expect("read body");
        assert!(n > 0, "body cut short");
        body.extend_from_slice(&chunk[..n]);
    }
    (head, body)
}

/// Waits until the server closes `stream` (EOF or reset), at most `secs`;
/// returns how long that took and the bytes read meanwhile.
async fn closed_after(stream: &mut TcpStream, secs: u64) -> (Duration, Vec<u8>) {
    let start = Instant::now();
    let mut seen = Vec::new();
    let mut chunk = [0u8; 1024];
    loop {
        match tokio::time::timeout(Duration::from_secs(secs), stream.read(&mut chunk)).await {
            Err(_) => panic!("still open after {secs} s"),
            Ok(Ok(0)) | Ok(Err(_)) => return (start.elapsed(), seen),
            Ok(Ok(n)) => seen.extend_from_slice(&chunk[..n]),
        }
    }
}

const LIVEZ: &[u8] = b"GET /livez HTTP/1.1\r\nhost: ridgeline\r\n\r\n";

#[tokio::test]
async fn an_idle_keep_alive_connection_is_closed_after_the_idle_timeout() {
    let server = start(edge_config()).await;
    let mut stream = connect(&server).await;
    stream.write_all(LIVEZ).await.expect("write");
    let (head, _) = read_response(&mut stream).await;
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    // Kept alive past the 1 s header-read timeout, closed at the 3 s idle one.
    let (after, bytes) = closed_after(&mut stream, 10).await;
    assert!(bytes.is_empty(), "{:?}", String::from_utf8_lossy(&bytes));
    assert!(
        after >= Duration::from_millis(2700) && after < Duration::from_millis(4500),
        "closed after {after:?}"
    );
}

#[tokio::test]
async fn a_connection_in_use_again_within_the_idle_timeout_stays_open() {
    let server = start(edge_config()).await;
    let mut stream = connect(&server).await;
    for _ in 0..3 {
        stream.write_all(LIVEZ).await.expect("write");
        let (head, _) = read_response(&mut stream).await;
        assert!(head.starts_with("HTTP/1.1 200"), "{head}");
        tokio::time::sleep(Duration::from_millis(1500)).await;
    }
}

#[tokio::test]
async fn a_slow_header_sender_is_cut_off_after_the_header_read_timeout() {
    let server = start(edge_config()).await;
    let mut stream = connect(&server).await;
    stream
        .write_all(b"GET /livez HTTP/1.1\r\nhost: ridgeline\r\n")
        .await
        .expect("write");
    let (mut reader, mut writer) = stream.into_split();
    // Slowloris: one byte of a never-ending header every 200 ms.
    let dripping = tokio::spawn(async move {
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(8) {
            if writer.write_all(b"x").await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    });
    let start = Instant::now();
    let mut answer = Vec::new();
    let mut chunk = [0u8; 256];
    let after = loop {
        match tokio::time::timeout(Duration::from_secs(6), reader.read(&mut chunk)).await {
            Err(_) => panic!("the slow sender was not cut off within 6 s"),
            Ok(Ok(0)) | Ok(Err(_)) => break start.elapsed(),
            Ok(Ok(n)) => answer.extend_from_slice(&chunk[..n]),
        }
    };
    dripping.abort();
    assert!(answer.is_empty(), "{:?}", String::from_utf8_lossy(&answer));
    assert!(
        after >= Duration::from_millis(700) && after < Duration::from_millis(2500),
        "cut after {after:?}"
    );
    // A client that connects and says nothing is cut at the same time.
    let mut silent = connect(&server).await;
    let (after, _) = closed_after(&mut silent, 6).await;
    assert!(after < Duration::from_millis(2500), "{after:?}");
    // The server itself is fine.
    let mut stream = connect(&server).await;
    stream.write_all(LIVEZ).await.expect("write");
    assert!(read_response(&mut stream)
        .await
        .0
        .starts_with("HTTP/1.1 200"));
}

#[tokio::test]
async fn a_declared_body_over_the_limit_gets_413_without_100_continue() {
    let server = start(edge_config()).await;
    let request = |length: usize| {
        format!(
            "POST /v1/jobs HTTP/1.1\r\nhost: ridgeline\r\ncontent-type: application/json\r\n\
             content-length: {length}\r\nexpect: 100-continue\r\n\r\n"
        )
    };
    // Within the limit: hyper asks for the body (so the test can tell).
    let mut stream = connect(&server).await;
    stream
        .write_all(request(100).as_bytes())
        .await
        .expect("write");
    let (head, _) = read_head(&mut stream).await;
    assert!(head.starts_with("HTTP/1.1 100 Continue"), "{head}");

    // 17 MiB over a 4 KiB limit: 413 at once, no 100 Continue, no body sent.
    let mut stream = connect(&server).await;
    stream
        .write_all(request(17 * 1024 * 1024).as_bytes())
        .await
        .expect("write");
    let (head, body) = read_response(&mut stream).await;
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert_eq!(
        header(&head, "content-type"),
        Some("application/problem+json")
    );
    assert!(
        header(&head, "x-request-id").is_some_and(|id| !id.is_empty()),
        "{head}"
    );
    let problem: Value = serde_json::from_slice(&body).expect("problem");
    assert_eq!(problem["limit"], "max_body_bytes");
    assert_eq!(problem["limit_value"], 4096);
}

#[tokio::test]
async fn requests_hyper_cannot_parse_get_a_problem_with_a_request_id() {
    let server = start(edge_config()).await;
    let mut cases: Vec<(Vec<u8>, &str)> = vec![(
        b"GET /livez HTTP/1.1 trailing garbage\r\nhost: x\r\n\r\n".to_vec(),
        "HTTP/1.1 400",
    )];
    let mut many = String::from("GET /livez HTTP/1.1\r\nhost: x\r\n");
    for i in 0..1000 {
        many.push_str(&format!("x-h{i}: v\r\n"));
    }
    many.push_str("\r\n");
    cases.push((many.into_bytes(), "HTTP/1.1 431"));
    for (request, status) in cases {
        let mut stream = connect(&server).await;
        stream.write_all(&request).await.expect("write");
        let (head, body) = read_response(&mut stream).await;
        assert!(head.starts_with(status), "{head}");
        assert_eq!(
            header(&head, "content-type"),
            Some("application/problem+json"),
            "{head}"
        );
        assert!(
            header(&head, "x-request-id").is_some_and(|id| id.len() == 36),
            "{head}"
        );
        let problem: Value = serde_json::from_slice(&body).expect("problem");
        assert_eq!(
            problem["status"].as_u64(),
            status[9..].parse().ok(),
            "{problem}"
        );
        assert!(problem["type"]
            .as_str()
            .is_some_and(|t| t.starts_with("urn:ridgeline:problem:")));
        assert!(problem["detail"].is_string());
        // hyper closes the connection after its answer.
        let (_, rest) = closed_after(&mut stream, 5).await;
        assert!(rest.is_empty());
    }
}

#[tokio::test]
async fn connections_over_the_cap_wait_until_one_closes() {
    let server = start({
        let mut config = small_config();
        config.server.max_connections = 2;
        config.server.header_read_timeout_seconds = 30;
        config
    })
    .await;
    let mut first = connect(&server).await;
    let second = connect(&server).await;
    // Both are served (the cap is on connections, not requests).
    first.write_all(LIVEZ).await.expect("write");
    assert!(read_response(&mut first)
        .await
        .0
        .starts_with("HTTP/1.1 200"));

    let mut third = connect(&server).await;
    third.write_all(LIVEZ).await.expect("write");
    let mut chunk = [0u8; 64];
    let waited = tokio::time::timeout(Duration::from_millis(800), third.read(&mut chunk)).await;
    assert!(
        waited.is_err(),
        "a third connection was served over a cap of 2"
    );
    drop(second);
    let (head, _) = read_response(&mut third).await;
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
}
