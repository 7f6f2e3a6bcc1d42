//! `Idempotency-Key`: a repeated submission gets what the first one made.

use super::error::{ServiceError, ServiceResult};
use super::owner::Caller;
use super::store::{KeyRecord, KeyScope, Store};
use super::time::Timestamp;
use crate::planning::ValidationErrors;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

pub(super) struct Idempotency {
    store: Arc<dyn Store>,
    /// How long a key is remembered.
    window: Duration,
    /// Serialises the submissions that carry a key on this replica.
    serial: Mutex<()>,
}

impl Idempotency {
    pub fn new(store: Arc<dyn Store>, window: Duration) -> Self {
        Idempotency {
            store,
            window,
            serial: Mutex::new(()),
        }
    }

    /// Submits once per (scope, API key, idempotency key) within the
    /// window: `key` is the client's key with the request's fingerprint.
    /// A repeat of the same request gets what the first one made (`true`
    /// = replayed, read by `find`), a different request under the key is
    /// refused. Two API keys' idempotency keys never meet, and a key whose
    /// job or study has been forgotten (retention) is free again.
    pub fn once<T>(
        &self,
        scope: KeyScope,
        caller: &Caller,
        key: Option<(&str, &str)>,
        find: impl Fn(&str) -> ServiceResult<Option<T>>,
        submit: impl FnOnce(Option<&KeyRecord>) -> ServiceResult<T>,
    ) -> ServiceResult<(T, bool)> {
        let Some((key, fingerprint)) = key else {
            return submit(None).map(|made| (made, false));
        };
        // Stored under the owner's id; shown to the client as it sent it.
        let stored_key = match caller.owner() {
            Some(owner) => format!("{owner}/{key}"),
            None => key.to_string(),
        };
        let (shown, key) = (key, stored_key.as_str());
        // Serialised here; across replicas the store refuses a second use
        // made meanwhile (`replaces`), and the request replays the first.
        let _serial = self.serial.lock().unwrap_or_else(PoisonError::into_inner);
        let replay = |used: &KeyRecord| -> ServiceResult<Option<T>> {
            let Some(found) = find(&used.resource)? else {
                return Ok(None);
            };
            if used.fingerprint != fingerprint {
                return Err(ServiceError::Invalid(ValidationErrors::single(
                    "Idempotency-Key",
                    format!(
                        "{shown:?} was used for a different request ({})",
                        used.resource
                    ),
                )));
            }
            Ok(Some(found))
        };
        let window_start = Timestamp::ago(self.window);
        let used = self.store.idempotency_key(scope, key)?;
        if let Some(used) = used.as_ref().filter(|u| u.created_at >= window_start) {
            if let Some(found) = replay(used)? {
                return Ok((found, true));
            }
        }
        // Stored with the job or study, in the same transaction.
        let record = KeyRecord {
            scope,
            key: key.to_string(),
            fingerprint: fingerprint.to_string(),
            resource: String::new(),
            created_at: Timestamp::now(),
            replaces: used.map(|u| u.created_at),
        };
        match submit(Some(&record)) {
            Err(ServiceError::Store(e)) if e.key_taken => {
                // Another replica's use, committed meanwhile with its job.
                let used = self.store.idempotency_key(scope, key)?;
                match used.as_ref().map(&replay).transpose()?.flatten() {
                    Some(found) => Ok((found, true)),
                    None => Err(ServiceError::Conflict(format!(
                        "the idempotency key {shown:?} is being used by another request; retry"
                    ))),
                }
            }
            made => made.map(|made| (made, false)),
        }
    }
}
