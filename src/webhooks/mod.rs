//! Webhooks: when a job or study with a `callback_url` ends, its final JSON
//! is POSTed there, signed with HMAC-SHA256 twice: the Standard Webhooks
//! headers ([`standard`]) and, for one more release, our own Stripe-style
//! ones ([`signature`]). Deliveries are retried with exponential backoff on the delivery
//! thread's own tokio runtime so deliveries never hold up a solver thread.
//!
//! Only hosts on a configured allow-list may be called back ([`allow_list`]):
//! otherwise a client could make the service send requests into the
//! network it runs in (SSRF).

mod allow_list;
mod delivery;
mod signature;
mod standard;

pub use allow_list::{CallbackPolicy, MAX_CALLBACK_URL_CHARS};
pub use delivery::{WebhookNotifier, WebhookSettings, MAX_BACKOFF};
pub use signature::{sign, signature_header, verify};
pub use standard::{
    check_secret, receiver_secret, signature as standard_signature, verify as verify_standard,
};

/// Standard Webhooks: the delivery's id (the same on every retry).
pub const STANDARD_ID_HEADER: &str = "webhook-id";
/// Standard Webhooks: the Unix time (s) the attempt was signed at.
pub const STANDARD_TIMESTAMP_HEADER: &str = "webhook-timestamp";
/// Standard Webhooks: `v1,<base64 HMAC-SHA256(key, "<id>.<timestamp>." + body)>`.
pub const STANDARD_SIGNATURE_HEADER: &str = "webhook-signature";

/// Header with the Unix time (s) the delivery attempt was signed at.
pub const TIMESTAMP_HEADER: &str = "Ridgeline-Timestamp";
/// Header `t=<unix>,v1=<hex HMAC-SHA256(secret, "<t>." + body)>`.
pub const SIGNATURE_HEADER: &str = "Ridgeline-Signature";
/// Header naming the event, e.g. `job.succeeded` or `study.failed`.
pub const EVENT_HEADER: &str = "Ridgeline-Event";
/// Header with the delivery's unique id (the same on every retry).
pub const DELIVERY_HEADER: &str = "Ridgeline-Delivery";
/// Header with the attempt number, from 1.
pub const ATTEMPT_HEADER: &str = "Ridgeline-Attempt";
