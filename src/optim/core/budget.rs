//! How much work a run may do.

use super::error::OptimError;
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
    /// any evaluation cap but not memory; see [`super::run_bytes`]).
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

    /// The rules every run keeps, whoever asks for it: a population of at
    /// least `min_population` (the minimum of the algorithm named
    /// `algorithm`, at least 1) and at most [`Budget::MAX_POPULATION`], at
    /// least one iteration, an evaluation limit (if any) of at least one. The
    /// executor checks them for every run, and a request's budget check
    /// (`planning::budget`) reports them in the same words, so no solver
    /// checks its population itself. The error names the field:
    /// `population`, `iterations` or `max_evaluations`.
    pub fn check(&self, algorithm: &str, min_population: usize) -> Result<(), OptimError> {
        if self.population < min_population {
            return Err(OptimError::budget(
                "population",
                format!(
                    "must be at least {min_population} for {algorithm}, got {}",
                    self.population
                ),
            ));
        }
        self.check_shape()
    }

    /// [`Budget::check`] without an algorithm (a custom solver's run).
    pub fn check_shape(&self) -> Result<(), OptimError> {
        if self.population < 1 {
            return Err(OptimError::budget(
                "population",
                "must be at least 1, got 0",
            ));
        }
        if self.population > Budget::MAX_POPULATION {
            return Err(OptimError::budget(
                "population",
                format!(
                    "must be at most {} (the limit max_population), got {}",
                    Budget::MAX_POPULATION,
                    self.population
                ),
            ));
        }
        if self.iterations < 1 {
            return Err(OptimError::budget(
                "iterations",
                "must be at least 1, got 0",
            ));
        }
        if self.max_evaluations == Some(0) {
            return Err(OptimError::budget(
                "max_evaluations",
                "must be at least 1, got 0",
            ));
        }
        Ok(())
    }
}
