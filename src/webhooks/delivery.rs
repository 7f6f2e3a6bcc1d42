//! Delivering webhooks through the store's outbox: a finished job's
//! webhook is written to the store first (so it survives a restart), then
//! a delivery thread with its own tokio runtime POSTs every pending one,
//! retrying with exponential backoff, and removes it once delivered or
//! given up. Solver threads only write the row and wake the thread; they
//! never wait on a receiver.
//!
//! Replicas on one store share the outbox: each delivery is claimed
//! ([`Store::claim_webhooks`]) for as long as all its attempts can take, so
//! one replica at a time sends it, and a replica that dies mid-delivery
//! leaves it to another once the claim has expired.
//!
//! Delivery is at least once: a crash after a receiver's 2xx but before the
//! row is removed sends it again later, with the same `Ridgeline-Delivery`
//! (and `webhook-id`) id.

use super::allow_list::CallbackPolicy;
use super::signature::signature_header;
use super::standard;
use super::{
    ATTEMPT_HEADER, DELIVERY_HEADER, EVENT_HEADER, SIGNATURE_HEADER, STANDARD_ID_HEADER,
    STANDARD_SIGNATURE_HEADER, STANDARD_TIMESTAMP_HEADER, TIMESTAMP_HEADER,
};
use crate::jobs::{
    unix_ms, Job, JobEvents, JobView, Lease, PendingWebhook, Store, Study, StudyView, Timestamp,
};
use crate::metrics::Metrics;
use std::collections::HashSet;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::sync::{mpsc, Semaphore};

/// Deliveries in flight at once (each may be waiting out a backoff).
const MAX_CONCURRENT_DELIVERIES: usize = 32;

/// How often the outbox is read even when nothing woke the thread.
const OUTBOX_POLL: Duration = Duration::from_secs(30);

/// Longest wait between two attempts.
pub const MAX_BACKOFF: Duration = Duration::from_secs(300);

/// How webhooks are signed, sent and retried.
#[derive(Clone, Debug)]
pub struct WebhookSettings {
    pub secret: Vec<u8>,
    pub max_attempts: u32,
    pub initial_backoff: Duration,
    pub timeout: Duration,
    pub queue_length: usize,
    pub policy: CallbackPolicy,
}

impl WebhookSettings {
    /// Wait after failed attempt `attempt` (1-based): initial × 2^(attempt−1), capped.
    pub fn backoff(&self, attempt: u32) -> Duration {
        let factor = 2u32.saturating_pow(attempt.saturating_sub(1));
        self.initial_backoff
            .checked_mul(factor)
            .map_or(MAX_BACKOFF, |d| d.min(MAX_BACKOFF))
    }

    /// The longest one delivery can take: every attempt timing out, and
    /// every backoff between them, with a minute to spare. A replica's
    /// claim on a delivery holds this long.
    pub fn longest_delivery(&self) -> Duration {
        let attempts = (1..self.max_attempts.max(1))
            .map(|attempt| self.backoff(attempt))
            .fold(Duration::ZERO, Duration::saturating_add);
        self.timeout
            .saturating_mul(self.max_attempts.max(1))
            .saturating_add(attempts)
            .saturating_add(Duration::from_secs(60))
    }
}

/// Turns finished jobs and studies with a `callback_url` into outbox rows.
pub struct WebhookNotifier {
    store: Arc<dyn Store>,
    /// Wakes the delivery thread (one pending wake is enough).
    wake: mpsc::Sender<()>,
    metrics: Arc<Metrics>,
    /// Most webhooks pending at once; more are dropped (and counted).
    outbox_limit: usize,
}

impl WebhookNotifier {
    /// Starts the delivery thread, which first sends what the outbox of
    /// `store` still holds from before a restart. Deliveries stop when the
    /// notifier is dropped and those in flight have ended; the rest wait
    /// in the outbox for the next start.
    pub fn start(
        settings: WebhookSettings,
        metrics: Arc<Metrics>,
        store: Arc<dyn Store>,
        replica: String,
    ) -> std::io::Result<WebhookNotifier> {
        let client = reqwest::Client::builder()
            .redirect(reqwest::redirect::Policy::none())
            .timeout(settings.timeout)
            .user_agent(concat!("ridgeline-webhooks/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(std::io::Error::other)?;
        let (wake, woken) = mpsc::channel(1);
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let outbox_limit = settings.queue_length;
        let outbox = Outbox {
            store: Arc::clone(&store),
            wake: wake.downgrade(),
            in_flight: Mutex::new(HashSet::new()),
            replica,
            slots: Arc::new(Semaphore::new(MAX_CONCURRENT_DELIVERIES)),
            client,
            settings,
            metrics: Arc::clone(&metrics),
        };
        std::thread::Builder::new()
            .name("ridgeline-webhooks".into())
            .spawn(move || runtime.block_on(Arc::new(outbox).run(woken)))?;
        Ok(WebhookNotifier {
            store,
            wake,
            metrics,
            outbox_limit,
        })
    }

    fn enqueue(&self, url: Option<&str>, event: String, body: serde_json::Result<Vec<u8>>) {
        let Some(url) = url else { return };
        let webhook = match body {
            Ok(body) => PendingWebhook {
                id: format!("dlv_{:032x}", rand::random::<u128>()),
                url: url.to_string(),
                event,
                body,
                created_at: Timestamp::now(),
            },
            Err(e) => {
                tracing::error!(error = %e, %event, "webhook body could not be serialised");
                return;
            }
        };
        let kept = match self.store.pending_webhook_count() {
            Ok(pending) if pending >= self.outbox_limit => Err("outbox full".to_string()),
            _ => self
                .store
                .insert_webhook(&webhook)
                .map_err(|e| format!("store error: {e}")),
        };
        if let Err(reason) = kept {
            tracing::warn!(
                delivery = %webhook.id, event = %webhook.event, url = %webhook.url,
                %reason, "webhook dropped"
            );
            self.metrics.webhook("dropped");
            return;
        }
        // Full means a wake is already pending: the thread will see this row.
        let _ = self.wake.try_send(());
    }
}

impl JobEvents for WebhookNotifier {
    fn job_finished(&self, job: &Job) {
        let event = format!("job.{}", job.run.status.as_str());
        self.enqueue(
            job.run.callback_url.as_deref(),
            event,
            serde_json::to_vec(&JobView::from(job)),
        );
    }

    fn study_finished(&self, study: &Study) {
        let event = format!("study.{}", study.run.status.as_str());
        self.enqueue(
            study.run.callback_url.as_deref(),
            event,
            serde_json::to_vec(&StudyView::from(study)),
        );
    }
}

/// The delivery thread's side of the outbox.
struct Outbox {
    store: Arc<dyn Store>,
    /// Lets a finished delivery wake the loop (weak: the notifier's drop
    /// closes the channel).
    wake: mpsc::WeakSender<()>,
    /// Ids being delivered now (each may be waiting out a backoff).
    in_flight: Mutex<HashSet<String>>,
    slots: Arc<Semaphore>,
    client: reqwest::Client,
    settings: WebhookSettings,
    metrics: Arc<Metrics>,
    /// The replica claims deliveries under this name.
    replica: String,
}

impl Outbox {
    fn in_flight(&self) -> std::sync::MutexGuard<'_, HashSet<String>> {
        self.in_flight
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Starts pending deliveries whenever woken, until the notifier is gone;
    /// then lets those in flight end.
    async fn run(self: Arc<Self>, mut woken: mpsc::Receiver<()>) {
        loop {
            self.start_pending();
            // Also look again now and then: a store error may have kept the
            // last look from starting anything.
            tokio::select! {
                wake = woken.recv() => if wake.is_none() { break },
                _ = tokio::time::sleep(OUTBOX_POLL) => {}
            }
        }
        let _ = self
            .slots
            .acquire_many(MAX_CONCURRENT_DELIVERIES as u32)
            .await;
    }

    /// Claims pending deliveries no replica holds, as far as the free
    /// slots go (oldest first), and starts them.
    fn start_pending(self: &Arc<Self>) {
        let free = self.slots.available_permits();
        if free == 0 {
            return;
        }
        let lease = Lease {
            replica: self.replica.clone(),
            claim: String::new(),
            expires_at_ms: unix_ms()
                .saturating_add(self.settings.longest_delivery().as_millis() as u64),
        };
        let pending = match self.store.claim_webhooks(&lease, free) {
            Ok(pending) => pending,
            Err(e) => {
                tracing::error!(error = %e, "cannot read the webhook outbox");
                return;
            }
        };
        for webhook in pending {
            if !self.in_flight().insert(webhook.id.clone()) {
                continue;
            }
            let Ok(slot) = Arc::clone(&self.slots).try_acquire_owned() else {
                self.in_flight().remove(&webhook.id);
                break;
            };
            let outbox = Arc::clone(self);
            tokio::spawn(async move {
                let outcome = match outbox.settings.policy.check(&webhook.url) {
                    Ok(_) => {
                        deliver(&outbox.client, &outbox.settings, &outbox.metrics, &webhook).await
                    }
                    // Queued before a restart under another allow-list.
                    Err(reason) => {
                        tracing::warn!(delivery = %webhook.id, url = %webhook.url, %reason,
                            "webhook dropped: its host is no longer allowed");
                        "dropped"
                    }
                };
                match outbox.store.remove_webhook(&webhook.id) {
                    Ok(()) => {
                        outbox.in_flight().remove(&webhook.id);
                    }
                    // Kept in flight: sent again after a restart, not now.
                    Err(e) => tracing::error!(delivery = %webhook.id, error = %e,
                        "cannot remove a finished webhook from the outbox; it is sent again after a restart"),
                }
                // Counted once its row is gone, so the count never runs ahead
                // of the outbox.
                outbox.metrics.webhook(outcome);
                drop(slot);
                if let Some(wake) = outbox.wake.upgrade() {
                    let _ = wake.try_send(());
                }
            });
        }
    }
}

fn unix_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Sends one delivery until a 2xx answer or the last attempt, and says
/// which (`delivered` or `failed`). Every attempt is signed afresh, so its
/// timestamp is current.
async fn deliver(
    client: &reqwest::Client,
    settings: &WebhookSettings,
    metrics: &Metrics,
    delivery: &PendingWebhook,
) -> &'static str {
    for attempt in 1..=settings.max_attempts {
        let timestamp = unix_now();
        let sent = client
            .post(&delivery.url)
            .header(reqwest::header::CONTENT_TYPE, "application/json")
            .header(EVENT_HEADER, &delivery.event)
            .header(DELIVERY_HEADER, &delivery.id)
            .header(ATTEMPT_HEADER, attempt.to_string())
            .header(STANDARD_ID_HEADER, &delivery.id)
            .header(STANDARD_TIMESTAMP_HEADER, timestamp.to_string())
            .header(
                STANDARD_SIGNATURE_HEADER,
                standard::signature(&settings.secret, &delivery.id, timestamp, &delivery.body),
            )
            .header(TIMESTAMP_HEADER, timestamp.to_string())
            .header(
                SIGNATURE_HEADER,
                signature_header(&settings.secret, timestamp, &delivery.body),
            )
            .body(delivery.body.clone())
            .send()
            .await;
        let failure = match sent {
            Ok(response) if response.status().is_success() => {
                tracing::info!(
                    delivery = %delivery.id, event = %delivery.event, attempt,
                    status = response.status().as_u16(), "webhook delivered"
                );
                return "delivered";
            }
            Ok(response) => format!("answered {}", response.status()),
            Err(e) => format!("failed: {e}"),
        };
        if attempt == settings.max_attempts {
            tracing::warn!(
                delivery = %delivery.id, event = %delivery.event, url = %delivery.url,
                attempt, failure, "webhook given up"
            );
            return "failed";
        }
        let wait = settings.backoff(attempt);
        tracing::info!(
            delivery = %delivery.id, event = %delivery.event, attempt, failure,
            retry_in_ms = wait.as_millis() as u64, "webhook attempt failed; retrying"
        );
        metrics.webhook("retried");
        tokio::time::sleep(wait).await;
    }
    "failed"
}
