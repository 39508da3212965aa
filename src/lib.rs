//! wetclutch: wet-clutch drag-torque prediction as a library, a CLI and an HTTP service.
//!
//! - [`schema`]: the user-facing design schema (units in every field name), validation, presets,
//!   and the one conversion to the engine's SI `Design`.
//! - [`report`]: results in user units: CSV, JSON shapes and the SVG plot.
//! - [`store`]: SQLite storage (designs, jobs, results).
//! - [`jobs`]: the durable queue, worker pool and job executors.
//! - [`api`]: the axum HTTP API and its OpenAPI document.
//! - [`server`]: `wetclutch serve`; [`cli`]: `wetclutch sweep` and `wetclutch optimize`.
//!
//! The physics lives in the `wetclutch-engine` crate, which knows nothing of HTTP or SQL.

pub mod api;
pub mod cli;
pub mod jobs;
pub mod report;
pub mod schema;
pub mod server;
pub mod store;
