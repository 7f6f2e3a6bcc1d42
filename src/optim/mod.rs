//! The optimizer core: box-constrained black-box minimisation with
//! population metaheuristics (NQSMA, MTBO, DBO, GWO, WOA, SPSO, CMA-ES,
//! L-SHADE). Knows nothing about UAVs.
//!
//! Three layers, after argmin (problem, solver, executor and observer kept
//! apart; each solver describes itself):
//! - `core/` names no algorithm. A [`Problem`] is a dimension, a [`Bounds`]
//!   box and a cost function; an algorithm is a [`Solver`] step function
//!   (`init`, `next_iter`) that owns its population; [`run_solver`] is the
//!   one driver loop that counts evaluations, records convergence, enforces
//!   the [`Budget`] and asks the [`Observer`] whether to go on. Shared
//!   helpers (populations, initialisers, parameter ranges, memory units)
//!   live there too.
//! - `algorithms/` holds one file per algorithm; each describes itself
//!   through the [`Algorithm`] trait (name, literature, parameters with
//!   defaults and ranges, minimum population, validation, its solver, its
//!   memory) and uses only `core`.
//! - `spec.rs` declares [`AlgorithmSpec`] (serde-tagged), the one list of
//!   algorithms, and dispatches to their [`Algorithm`] impls; [`catalogue`]
//!   describes them. `run.rs` runs a spec ([`run`]) and estimates its
//!   memory ([`run_bytes`]).
//! - Determinism: all random draws are sequential from one
//!   `ChaCha8Rng::seed_from_u64(seed)`; only evaluations run in parallel,
//!   so the same seed gives bit-identical results on any thread count.

mod algorithms;
mod core;
pub mod nonfinite;
mod run;
mod spec;
pub mod tagged_schema;
mod test_functions;

#[cfg(test)]
mod tests;

// `self::`: a bare `core::` would be ambiguous with the `core` crate.
pub use self::core::{
    convergence_bytes, peak_rss_bytes, result_bytes, run_solver, Bounds, Budget, BufferShape,
    Context, Control, ConvergencePoint, NoObserver, Observer, OptimError, Outcome, ParameterInfo,
    Problem, Progress, Sel0Orbit, Solver, StopReason,
};
pub use algorithms::{
    Algorithm, AlgorithmInfo, CmaesParams, DboParams, GroupSplit, GwoParams, LeaderUpdate,
    LshadeParams, MtboParams, NqsmaParams, RandomWhale, SpiralL, SpsoParams, WoaParams,
};
pub use run::{run, run_bytes, run_seeded};
pub use spec::{catalogue, AlgorithmSpec};
pub use test_functions::{Rastrigin, Rosenbrock, Sphere};

#[cfg(test)]
use algorithms::MtboEngine;
