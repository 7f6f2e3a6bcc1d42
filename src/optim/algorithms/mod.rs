//! The algorithms, one file each: its equations and order of random draws,
//! its parameters, its [`Solver`](super::Solver), and its
//! [`Algorithm`] impl, through which it describes itself. NQSMA is MTBO's
//! engine with four strategy switches, so `nqsma` builds on `mtbo`.

mod algorithm;
mod cmaes;
mod dbo;
mod gwo;
mod lshade;
mod mtbo;
mod nqsma;
mod spso;
mod woa;

pub use algorithm::{Algorithm, AlgorithmInfo};
pub use cmaes::CmaesParams;
pub use dbo::{DboParams, GroupSplit};
pub use gwo::{GwoParams, LeaderUpdate};
pub use lshade::LshadeParams;
pub use mtbo::MtboParams;
pub use nqsma::NqsmaParams;
pub use spso::SpsoParams;
pub use woa::{RandomWhale, SpiralL, WoaParams};

#[cfg(test)]
pub(super) use mtbo::MtboEngine;
