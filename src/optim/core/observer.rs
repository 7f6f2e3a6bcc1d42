//! Per-iteration progress reports and cooperative cancellation.

use serde::Serialize;

/// What the executor reports after every completed iteration.
#[derive(Clone, Copy, Debug, Serialize, utoipa::ToSchema)]
pub struct Progress {
    /// Number of iterations completed so far (1 after the first one).
    pub iteration: usize,
    /// The budget's iteration count T.
    pub max_iterations: usize,
    /// Objective evaluations used so far (including initialisation).
    pub evaluations: u64,
    /// Best cost found so far.
    pub best_cost: f64,
}

/// An observer's answer: go on, or stop after this iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Keep iterating.
    Continue,
    /// Stop now; the run ends with [`StopReason::Cancelled`](super::StopReason::Cancelled).
    Stop,
}

/// Called once per completed iteration.
pub trait Observer {
    /// Inspect progress and decide whether to continue.
    fn observe(&mut self, progress: &Progress) -> Control;
}

/// An observer that always continues.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _progress: &Progress) -> Control {
        Control::Continue
    }
}

impl<F: FnMut(&Progress) -> Control> Observer for F {
    fn observe(&mut self, progress: &Progress) -> Control {
        self(progress)
    }
}
