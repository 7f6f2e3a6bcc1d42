//! How much work a run may do.

use std::time::Instant;

/// Population size, iteration count and optional evaluation / wall-clock
/// limits of one run. Enforced by the [executor](super::run) only.
#[derive(Clone, Debug)]
pub struct Budget {
    /// Population size N (at least the algorithm's minimum).
    pub population: usize,
    /// Number of iterations T (at least 1).
    pub iterations: usize,
    /// Stop once this many evaluations have been used. Checked after
    /// initialisation and after every iteration, so a run may overshoot it
    /// by at most one iteration's (or the initialisation's) evaluations.
    pub max_evaluations: Option<u64>,
    /// Stop once this instant has passed (checked at the same points).
    pub deadline: Option<Instant>,
}

impl Budget {
    /// Largest population accepted: a cap of its own, whatever the
    /// evaluation budget (a population of a million with one iteration fits
    /// any evaluation cap but not memory; see [`super::memory`]).
    pub const MAX_POPULATION: usize = 10_000;

    /// `population` members for `iterations` iterations, no other limit.
    pub fn new(population: usize, iterations: usize) -> Budget {
        Budget {
            population,
            iterations,
            max_evaluations: None,
            deadline: None,
        }
    }

    /// Adds an evaluation limit.
    pub fn with_max_evaluations(mut self, max_evaluations: u64) -> Budget {
        self.max_evaluations = Some(max_evaluations);
        self
    }

    /// Adds a wall-clock deadline.
    pub fn with_deadline(mut self, deadline: Instant) -> Budget {
        self.deadline = Some(deadline);
        self
    }
}
