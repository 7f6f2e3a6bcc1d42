//! Ridgeline: safe, short, smooth 3-D UAV paths over real terrain.
//!
//! Dependencies point one way. This table is the rule; the integration
//! test `architecture` reads it and fails on any `crate::` path (tests
//! included) that it does not allow.
//!
//! | module | may use |
//! |---|---|
//! | `api` | config, export, geo, jobs, metrics, optim, planning, plot, terrain, webhooks |
//! | `cli` | export, geo, optim, planning, plot, terrain |
//! | `config` | jobs, webhooks |
//! | `webhooks` | jobs, metrics |
//! | `metrics` | jobs |
//! | `jobs` | optim, planning, terrain |
//! | `export` | geo, planning, terrain |
//! | `plot` | planning, terrain |
//! | `geo` | terrain |
//! | `planning` | optim, terrain |
//! | `optim` | |
//! | `terrain` | |
pub mod api;
pub mod cli;
pub mod config;
pub mod export;
pub mod geo;
pub mod jobs;
pub mod metrics;
pub mod optim;
pub mod planning;
pub mod plot;
pub mod terrain;
pub mod webhooks;
