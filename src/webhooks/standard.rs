//! Standard Webhooks signatures (<https://www.standardwebhooks.com/>), so
//! receivers can verify deliveries with that spec's libraries instead of
//! copying our verifier: `webhook-signature: v1,<base64 HMAC-SHA256(key,
//! "<webhook-id>.<webhook-timestamp>." + body)>`.
//!
//! The spec's secrets are `whsec_<base64 key>`. A configured secret of that
//! form signs with its decoded key, as the libraries do; any other secret
//! signs with its own bytes, and receivers are given `whsec_` + base64 of
//! them ([`receiver_secret`]).

use base64::engine::general_purpose::STANDARD;
use base64::Engine;
use hmac::{Hmac, Mac};
use sha2::Sha256;

type HmacSha256 = Hmac<Sha256>;

/// The prefix of a Standard Webhooks secret.
pub const SECRET_PREFIX: &str = "whsec_";

/// The HMAC key a configured secret stands for.
pub fn signing_key(secret: &[u8]) -> Vec<u8> {
    std::str::from_utf8(secret)
        .ok()
        .and_then(|s| s.strip_prefix(SECRET_PREFIX))
        .and_then(|key| STANDARD.decode(key).ok())
        .filter(|key| !key.is_empty())
        .unwrap_or_else(|| secret.to_vec())
}

/// What a receiver gives its Standard Webhooks library for `secret`.
pub fn receiver_secret(secret: &[u8]) -> String {
    format!("{SECRET_PREFIX}{}", STANDARD.encode(signing_key(secret)))
}

fn mac(key: &[u8], id: &str, timestamp: u64, body: &[u8]) -> HmacSha256 {
    let mut mac = match HmacSha256::new_from_slice(key) {
        Ok(mac) => mac,
        Err(_) => unreachable!("HMAC accepts keys of any length"),
    };
    mac.update(id.as_bytes());
    mac.update(b".");
    mac.update(timestamp.to_string().as_bytes());
    mac.update(b".");
    mac.update(body);
    mac
}

/// The `webhook-signature` header value of one delivery attempt.
pub fn signature(secret: &[u8], id: &str, timestamp: u64, body: &[u8]) -> String {
    let digest = mac(&signing_key(secret), id, timestamp, body).finalize();
    format!("v1,{}", STANDARD.encode(digest.into_bytes()))
}

/// Checks a `webhook-signature` header (space-separated `v1,<base64>`
/// signatures) in constant time, with the spec's timestamp tolerance.
pub fn verify(
    secret: &[u8],
    id: &str,
    timestamp: u64,
    header: &str,
    body: &[u8],
    now: u64,
    tolerance_secs: u64,
) -> bool {
    if now.abs_diff(timestamp) > tolerance_secs {
        return false;
    }
    let key = signing_key(secret);
    header.split(' ').any(|signature| {
        signature
            .strip_prefix("v1,")
            .and_then(|b64| STANDARD.decode(b64).ok())
            .is_some_and(|bytes| mac(&key, id, timestamp, body).verify_slice(&bytes).is_ok())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test vector of the Standard Webhooks reference libraries.
    const SECRET: &str = "whsec_MfKQ9r8GKYqrTwjUPD8ILPZIo2LaLaSw";
    const ID: &str = "msg_p5jXN8AQM9LWM0D4loKWxJek";
    const TIMESTAMP: u64 = 1_614_265_330;
    const BODY: &[u8] = br#"{"test": 2432232314}"#;

    #[test]
    fn signs_the_reference_libraries_test_vector() {
        assert_eq!(
            signature(SECRET.as_bytes(), ID, TIMESTAMP, BODY),
            "v1,g0hM9SsE+OTPJTGt/tmIKtSyZlE3uFJELVlNIOLJ1OE="
        );
        assert_eq!(receiver_secret(SECRET.as_bytes()), SECRET);
    }

    #[test]
    fn a_plain_secret_signs_with_its_bytes_and_is_handed_out_encoded() {
        let plain = b"hmac-secret";
        assert_eq!(signing_key(plain), plain);
        assert_eq!(receiver_secret(plain), "whsec_aG1hYy1zZWNyZXQ=");
        // The handed-out secret signs the same bytes.
        assert_eq!(
            signature(receiver_secret(plain).as_bytes(), ID, 5, BODY),
            signature(plain, ID, 5, BODY)
        );
        // Not base64 after the prefix: the whole string is the key.
        assert_eq!(signing_key(b"whsec_!!"), b"whsec_!!");
    }

    #[test]
    fn verifies_any_listed_signature_within_the_tolerance_only() {
        let good = signature(SECRET.as_bytes(), ID, TIMESTAMP, BODY);
        let header = format!("v1,AAAA {good}");
        let now = TIMESTAMP + 100;
        assert!(verify(
            SECRET.as_bytes(),
            ID,
            TIMESTAMP,
            &header,
            BODY,
            now,
            300
        ));
        assert!(!verify(b"other", ID, TIMESTAMP, &header, BODY, now, 300));
        assert!(!verify(
            SECRET.as_bytes(),
            "msg_2",
            TIMESTAMP,
            &header,
            BODY,
            now,
            300
        ));
        assert!(!verify(
            SECRET.as_bytes(),
            ID,
            TIMESTAMP,
            &header,
            b"{}",
            now,
            300
        ));
        assert!(!verify(
            SECRET.as_bytes(),
            ID,
            TIMESTAMP,
            &good,
            BODY,
            now + 1000,
            300
        ));
        assert!(!verify(
            SECRET.as_bytes(),
            ID,
            TIMESTAMP,
            "v2,abc",
            BODY,
            now,
            300
        ));
    }
}
