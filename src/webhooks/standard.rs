//! Standard Webhooks signatures (<https://www.standardwebhooks.com/>), so
//! receivers can verify deliveries with that spec's libraries instead of
//! copying our verifier: `webhook-signature: v1,<base64 HMAC-SHA256(key,
//! "<webhook-id>.<webhook-timestamp>." + body)>`.
//!
//! The spec's secrets are `whsec_<base64 key>`. A configured secret of that
//! form signs with its decoded key, as the libraries do; any other secret
//! signs with its own bytes, and receivers are given `whsec_` + base64 of
//! them ([`receiver_secret`]).

use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig, STANDARD};
use base64::engine::DecodePaddingMode;
use base64::Engine;
use hmac::{Hmac, Mac};
use sha2::Sha256;

type HmacSha256 = Hmac<Sha256>;

/// The prefix of a Standard Webhooks secret.
pub const SECRET_PREFIX: &str = "whsec_";

/// Standard base64 with or without its padding, as the spec's libraries
/// read a secret.
const LENIENT: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

/// The key of a `whsec_` secret, if `secret` is one.
fn whsec_key(secret: &[u8]) -> Option<Result<Vec<u8>, base64::DecodeError>> {
    let key = std::str::from_utf8(secret)
        .ok()?
        .strip_prefix(SECRET_PREFIX)?;
    Some(LENIENT.decode(key))
}

/// Refuses a `whsec_` secret whose key is not base64 (or is empty): the
/// receivers' libraries would decode it differently, or not at all, and
/// every delivery would fail their check.
pub fn check_secret(secret: &[u8]) -> Result<(), String> {
    match whsec_key(secret) {
        Some(Ok(key)) if !key.is_empty() => Ok(()),
        Some(_) => Err(format!(
            "--webhook-secret starts with {SECRET_PREFIX} but what follows is not a base64 key; \
             give a whsec_<base64> secret or one without the prefix"
        )),
        None => Ok(()),
    }
}

/// The HMAC key a configured secret stands for.
pub fn signing_key(secret: &[u8]) -> Vec<u8> {
    match whsec_key(secret) {
        Some(Ok(key)) if !key.is_empty() => key,
        // Refused at start-up by `check_secret`; signed as plain bytes if
        // a caller skipped it.
        _ => secret.to_vec(),
    }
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
        // Not base64 after the prefix: refused at start-up.
        assert!(check_secret(b"whsec_!!").is_err());
        assert!(check_secret(b"whsec_").is_err());
        assert!(check_secret(b"hmac-secret").is_ok());
        assert!(check_secret(SECRET.as_bytes()).is_ok());
    }

    #[test]
    fn an_unpadded_whsec_secret_has_the_padded_ones_key() {
        // As the spec's libraries read it: padding optional.
        let padded = receiver_secret(b"0123456789abcdef0");
        assert!(padded.ends_with('='), "{padded}");
        let unpadded = padded.trim_end_matches('=');
        assert!(check_secret(unpadded.as_bytes()).is_ok());
        assert_eq!(signing_key(unpadded.as_bytes()), b"0123456789abcdef0");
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
