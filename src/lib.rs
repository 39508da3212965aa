//! wetclutch: wet-clutch drag-torque prediction as a library, a CLI and an HTTP service.
//!
//! The rooms of the service crate, each importing only those listed before it (and the
//! library crates):
//!
//! - [`schema`]: everything a user sends: the design schema (units in every field name), the
//!   sweep, optimisation and calibration requests (as posted and as stored), the one validator
//!   of user ranges, and the one conversion to the engine's SI types.
//! - [`report`]: results in user units: CSV, JSON shapes, the SVG charts and stored sweeps
//!   compared.
//! - [`telemetry`]: log set-up and the metrics registry.
//! - [`store`]: all SQL (designs, jobs, the queue's transitions, results), behind one
//!   interface over two backends: SQLite, or PostgreSQL shared by several nodes.
//! - [`jobs`]: the worker pool, the executor of each job kind, the maintenance services.
//! - [`api`]: the axum HTTP API and its OpenAPI document.
//! - [`server`]: `wetclutch serve` and `wetclutch worker`; [`cli`]: `wetclutch sweep`,
//!   `optimize`, `calibrate`, `backup` and `token`.
//!
//! The physics lives in `wetclutch-engine`, generic optimisation in `wetclutch-optim`, the
//! groove optimisation in `wetclutch-groove` and the fitting of the engine's coefficients in
//! `wetclutch-calibrate`; none of them knows anything of HTTP or SQL.

pub mod api;
pub mod cli;
pub mod jobs;
pub mod report;
pub mod schema;
pub mod server;
pub mod store;
pub mod telemetry;
