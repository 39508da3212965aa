//! wetclutch: wet-clutch drag-torque prediction as a library, a CLI and an HTTP service.
//!
//! The rooms of the service crate, each importing only those listed before it (and the
//! library crates):
//!
//! - [`schema`]: everything a user sends: the design schema (units in every field name), the
//!   sweep and optimisation requests, the one validator of user ranges, and the one conversion
//!   to the engine's SI types.
//! - [`report`]: results in user units: CSV, JSON shapes and the SVG plots.
//! - [`telemetry`]: log set-up and the metrics registry.
//! - [`store`]: all SQL: designs, jobs, the queue's transitions, results.
//! - [`jobs`]: the worker pool, the executor of each job kind, the maintenance services.
//! - [`api`]: the axum HTTP API and its OpenAPI document.
//! - [`server`]: `wetclutch serve`; [`cli`]: `wetclutch sweep` and `wetclutch optimize`.
//!
//! The physics lives in `wetclutch-engine` and the groove optimisation in `wetclutch-groove`;
//! neither knows anything of HTTP or SQL.

pub mod api;
pub mod cli;
pub mod jobs;
pub mod report;
pub mod schema;
pub mod server;
pub mod store;
pub mod telemetry;
