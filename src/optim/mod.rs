//! The optimizer core: box-constrained black-box minimisation with
//! population metaheuristics (NQSMA, MTBO, DBO, GWO, WOA). Knows nothing
//! about UAVs.
//!
//! - A [`Problem`] is a dimension, a [`Bounds`] box and a cost function.
//! - An algorithm is a [`Solver`] step function (`init`, `next_iter`) that
//!   owns its population; [`run`] is the one driver loop that counts
//!   evaluations, records convergence, enforces the [`Budget`] and asks the
//!   [`Observer`] whether to go on.
//! - [`AlgorithmSpec`] (serde-tagged) selects an algorithm and its
//!   parameters; [`catalogue`] describes them.
//! - Determinism: all random draws are sequential from one
//!   `ChaCha8Rng::seed_from_u64(seed)`; only evaluations run in parallel,
//!   so the same seed gives bit-identical results on any thread count.

mod budget;
mod cmaes;
mod context;
mod dbo;
mod error;
mod executor;
mod gwo;
mod init;
mod lshade;
mod memory;
mod mtbo;
pub mod nonfinite;
mod nqsma;
mod observer;
mod outcome;
mod population;
mod problem;
mod solver;
mod spec;
mod spso;
pub mod tagged_schema;
mod test_functions;
mod woa;

#[cfg(test)]
mod tests;

pub use budget::Budget;
pub use cmaes::CmaesParams;
pub use context::Context;
pub use dbo::{DboParams, GroupSplit};
pub use error::OptimError;
pub use executor::{run, run_seeded, run_solver};
pub use gwo::{GwoParams, LeaderUpdate};
pub use init::Sel0Orbit;
pub use lshade::LshadeParams;
pub use memory::{convergence_bytes, peak_rss_bytes, result_bytes, run_bytes};
pub use mtbo::MtboParams;
pub use nqsma::NqsmaParams;
pub use observer::{Control, NoObserver, Observer, Progress};
pub use outcome::{ConvergencePoint, Outcome, StopReason};
pub use problem::{Bounds, Problem};
pub use solver::Solver;
pub use spec::{catalogue, AlgorithmInfo, AlgorithmSpec, ParameterInfo};
pub use spso::SpsoParams;
pub use test_functions::{Rastrigin, Rosenbrock, Sphere};
pub use woa::{RandomWhale, SpiralL, WoaParams};
