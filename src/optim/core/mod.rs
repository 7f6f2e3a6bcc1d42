//! What every algorithm shares and no algorithm owns: the [`Problem`], the
//! [`Solver`] step-function interface, the one executor loop
//! ([`run_solver`]) with its [`Budget`], [`Observer`] and [`Outcome`], the
//! per-run [`Context`] (evaluations, random draws), and the helpers the
//! algorithms build on (populations, initialisers, parameter ranges,
//! memory units). Nothing here names an algorithm.

mod budget;
mod context;
mod error;
mod executor;
mod init;
mod memory;
mod observer;
mod outcome;
mod parameter;
mod population;
mod problem;
mod solver;

pub use budget::Budget;
pub use context::Context;
pub use error::OptimError;
pub use executor::run_solver;
pub use init::Sel0Orbit;
pub use memory::{convergence_bytes, peak_rss_bytes, result_bytes, BufferShape};
pub use observer::{Control, NoObserver, Observer, Progress};
pub use outcome::{ConvergencePoint, Outcome, StopReason};
pub use parameter::ParameterInfo;
pub use problem::{Bounds, Problem};
pub use solver::Solver;

// For the algorithms only.
pub(super) use init::{refraction_opposite, sel0_population, uniform_population};
pub(super) use parameter::{bool_info, choice_info, NumberParam};
pub(super) use population::{argmax, argmin, order_by_cost, Elite, Population};
pub(super) use problem::clip_between;

#[cfg(test)]
pub(super) use memory::FIXED_BYTES;
