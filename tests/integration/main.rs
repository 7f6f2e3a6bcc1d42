//! Every integration test, in one binary: one link instead of seventeen
//! (each separate test binary was another copy of the whole service, and
//! together they filled CI's disk).

mod support;

mod architecture;
mod auth;
mod bounds;
mod cli;
mod connections;
mod crash_loop;
mod dem_files;
mod documents;
mod export_http;
mod geo_cli;
mod geo_projection;
mod geo_upload;
mod http_api;
mod idempotency;
mod ids;
mod memory;
mod metrics;
mod objective;
mod objective_readings;
mod openapi_contract;
mod ownership;
mod paper_scenarios;
mod pictures;
mod postgres;
mod real_terrain;
mod replicas;
mod restart;
mod shutdown;
mod single_writer;
mod spso_profile;
mod store_errors;
mod terrain_store;
mod webhooks;
