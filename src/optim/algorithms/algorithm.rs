//! The trait through which each algorithm describes itself, in its own
//! file (argmin's model: a solver names and describes itself). What
//! [`AlgorithmSpec`](crate::optim::AlgorithmSpec) does per algorithm, it
//! asks the variant's parameters type through this trait.

use serde::Serialize;

use crate::optim::core::{BufferShape, OptimError, ParameterInfo, Solver};

/// An algorithm, as its parameters type: its name and literature, its
/// tunable parameters, the population it needs, and its solver.
///
/// Implemented once per algorithm, next to its equations; the request
/// schema, the catalogue (`GET /v1/algorithms`), validation, the budget
/// check and the memory estimate all read it.
pub trait Algorithm: Default {
    /// Name in requests and JSON (`{"name": "gwo"}`), lower case.
    const NAME: &'static str;
    /// One line describing it in the request schema.
    const SUMMARY: &'static str;
    /// Human-readable title in the catalogue.
    const TITLE: &'static str;
    /// Literature reference in the catalogue.
    const REFERENCE: &'static str;

    /// Catalogue entries: every tunable parameter with its default and
    /// allowed range.
    fn parameters() -> Vec<ParameterInfo>;

    /// Checks every parameter; the error names the field and its range,
    /// e.g. `nqsma.alpha must be in (0, 1), got 1.3`.
    fn validate(&self) -> Result<(), OptimError>;

    /// Smallest population the algorithm works with.
    fn min_population(&self) -> usize;

    /// The solver for `population` members. Called only once the
    /// parameters are valid and `population` is at least
    /// [`Algorithm::min_population`], so no solver checks its own size.
    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError>;

    /// Bytes of the buffers the solver holds at its peak, transient copies
    /// included (what `init` and `next_iter` hold at once); the executor's
    /// share of a run is added by [`BufferShape::run_bytes`].
    fn state_bytes(&self, shape: &BufferShape) -> u128;

    /// The algorithm's catalogue entry.
    fn info() -> AlgorithmInfo {
        AlgorithmInfo {
            name: Self::NAME,
            title: Self::TITLE,
            reference: Self::REFERENCE,
            parameters: Self::parameters(),
        }
    }
}

/// One entry of the algorithm catalogue.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct AlgorithmInfo {
    /// Name used in requests.
    pub name: &'static str,
    /// Human-readable title.
    pub title: &'static str,
    /// Literature reference.
    pub reference: &'static str,
    /// Tunable parameters.
    pub parameters: Vec<ParameterInfo>,
}
