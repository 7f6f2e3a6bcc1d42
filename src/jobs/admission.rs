//! Whether the queue takes a submission now: not while draining, not with
//! the queue full, not with the caller's key at its share of the queue.

use super::error::{ServiceError, ServiceResult};
use super::owner::{Caller, Owner};
use super::pool::QueueFull;
use super::runner::Runner;
use super::store::Store;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

pub(super) struct Admission {
    store: Arc<dyn Store>,
    runner: Arc<Runner>,
    /// Runs one API key may have waiting to be claimed.
    max_queued_per_key: usize,
    /// Serialises each API key's submissions (its quota check and its
    /// insert), one lock per key seen.
    owner_submissions: Mutex<HashMap<Owner, Arc<Mutex<()>>>>,
}

impl Admission {
    pub fn new(store: Arc<dyn Store>, runner: Arc<Runner>, max_queued_per_key: usize) -> Self {
        Admission {
            store,
            runner,
            max_queued_per_key,
            owner_submissions: Mutex::new(HashMap::new()),
        }
    }

    /// Whether a submission by `caller` would be taken now: not while
    /// draining (503), not with the queue full (503), not with the
    /// caller's key at its share of the queue (429).
    pub fn check(&self, caller: &Caller) -> ServiceResult<()> {
        if self.runner.is_shutting_down() {
            return Err(ServiceError::ShuttingDown);
        }
        let queue_length = self.runner.pool_stats().queue_length;
        if self.store.queued_runs(None)? >= queue_length {
            return Err(ServiceError::QueueFull(QueueFull { queue_length }));
        }
        if let Caller::Key(owner) = caller {
            let limit = self.max_queued_per_key;
            let queued = self.store.queued_runs(Some(owner))?;
            if queued >= limit {
                return Err(ServiceError::Quota {
                    limit: "max_queued_per_key",
                    value: limit as u64,
                    detail: format!(
                        "this API key has {queued} runs waiting to start, its limit \
                         max_queued_per_key = {limit}; retry once some have started"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Runs `queue` if the queue takes a submission by `caller` now
    /// ([`Admission::check`]), under the caller's key's lock: a key's
    /// concurrent requests cannot all pass its quota. The queue is the
    /// store's, shared by every replica: its bounds may be passed by the
    /// submissions in flight on other replicas at that moment.
    pub fn admitted<T>(
        &self,
        caller: &Caller,
        queue: impl FnOnce() -> ServiceResult<T>,
    ) -> ServiceResult<T> {
        let lock = self.submission_lock(caller);
        let _serial = lock
            .as_deref()
            .map(|l| l.lock().unwrap_or_else(PoisonError::into_inner));
        self.check(caller)?;
        queue()
    }

    /// The lock of `caller`'s submissions.
    fn submission_lock(&self, caller: &Caller) -> Option<Arc<Mutex<()>>> {
        let Caller::Key(owner) = caller else {
            return None;
        };
        let mut locks = self
            .owner_submissions
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        Some(Arc::clone(locks.entry(owner.clone()).or_default()))
    }
}
