//! Ridgeline: safe, short, smooth 3-D UAV paths over real terrain.
//!
//! Dependencies point one way: `cli → planning → {terrain, optim}`.
pub mod cli;
pub mod optim;
pub mod planning;
pub mod terrain;
