//! The synchronous `postgres` client drives each connection with a tokio
//! runtime of its own, and tokio panics when a runtime is started, or
//! dropped, on a thread that is already inside one ("Cannot start a
//! runtime from within a runtime"). The store is called from solver
//! threads and also from async handlers, so inside a runtime the database
//! work moves to a scoped OS thread of its own; elsewhere it runs in place.

use crate::jobs::store::{StoreError, StoreResult};

/// Whether this thread is inside a tokio runtime (or may be: a handle is
/// set inside `spawn_blocking` too, where moving is merely unneeded).
fn in_runtime() -> bool {
    tokio::runtime::Handle::try_current().is_ok()
}

/// Runs `work` where the synchronous client may block: here, or on a
/// scoped thread when this one is inside a tokio runtime. A panic in
/// `work` comes back to the caller as a panic.
pub fn off_runtime<T: Send>(work: impl FnOnce() -> StoreResult<T> + Send) -> StoreResult<T> {
    if !in_runtime() {
        return work();
    }
    std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("ridgeline-pg".into())
            .spawn_scoped(scope, work)
            .map_err(|e| StoreError::transient(format!("cannot start a database thread: {e}")))?;
        match worker.join() {
            Ok(value) => value,
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// Holds a value whose drop closes connections (a pool with idle clients,
/// each owning a runtime), and drops it off any tokio runtime.
pub struct DropOffRuntime<T: Send>(Option<T>);

impl<T: Send> DropOffRuntime<T> {
    pub fn new(value: T) -> Self {
        DropOffRuntime(Some(value))
    }

    /// The value (only drop takes it away, so this never fails in use).
    pub fn get(&self) -> StoreResult<&T> {
        self.0
            .as_ref()
            .ok_or_else(|| StoreError::permanent("the store is closed"))
    }
}

impl<T: Send> Drop for DropOffRuntime<T> {
    fn drop(&mut self) {
        let Some(value) = self.0.take() else {
            return;
        };
        if in_runtime() {
            std::thread::scope(|scope| {
                // If no thread can be started, the value drops here after all.
                let _ = std::thread::Builder::new()
                    .name("ridgeline-pg-close".into())
                    .spawn_scoped(scope, move || drop(value));
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_runs_in_place_outside_a_runtime() {
        let here = std::thread::current().id();
        let ran = off_runtime(|| Ok(std::thread::current().id())).expect("ran");
        assert_eq!(ran, here);
    }

    #[tokio::test]
    async fn work_moves_to_its_own_thread_inside_a_runtime() {
        let here = std::thread::current().id();
        let ran = off_runtime(|| {
            assert!(!in_runtime(), "the worker is outside the runtime");
            Ok(std::thread::current().id())
        })
        .expect("ran");
        assert_ne!(ran, here);
    }

    #[tokio::test]
    #[should_panic(expected = "inside the work")]
    async fn a_panic_in_the_work_reaches_the_caller() {
        let _ = off_runtime::<()>(|| panic!("inside the work"));
    }
}
