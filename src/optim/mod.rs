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

pub mod budget;
pub mod cmaes;
pub mod context;
pub mod dbo;
pub mod error;
pub mod executor;
pub mod gwo;
pub mod init;
pub mod lshade;
pub mod memory;
pub mod mtbo;
pub mod nonfinite;
pub mod nqsma;
pub mod observer;
pub mod outcome;
pub mod population;
pub mod problem;
pub mod solver;
pub mod spec;
pub mod spso;
pub mod tagged_schema;
pub mod test_functions;
pub mod woa;

#[cfg(test)]
mod tests;

pub use budget::Budget;
pub use cmaes::CmaesParams;
pub use context::Context;
pub use dbo::DboParams;
pub use error::OptimError;
pub use executor::{run, run_seeded, run_solver};
pub use gwo::GwoParams;
pub use lshade::LshadeParams;
pub use mtbo::MtboParams;
pub use nqsma::NqsmaParams;
pub use observer::{Control, NoObserver, Observer, Progress};
pub use outcome::{ConvergencePoint, Outcome, StopReason};
pub use problem::{Bounds, Problem};
pub use solver::Solver;
pub use spec::{catalogue, AlgorithmInfo, AlgorithmSpec, ParameterInfo};
pub use spso::SpsoParams;
pub use test_functions::{Rastrigin, Rosenbrock, Sphere};
pub use woa::WoaParams;
