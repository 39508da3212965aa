//! The groove optimisation of MODEL.md §7 (paper §4.2–4.4): the clutch-specific problem that
//! connects the drag-torque engine (`wetclutch-engine`) to the generic optimisers
//! (`wetclutch-optim`), and the staged pipeline whose every artefact is kept for audit.
//!
//! Module map:
//! - [`variables`]: the eight groove variables, their bounds and the mapping to a design.
//! - [`metrics`]: everything reported for one groove design (objectives, n_c, power, ψ, constraints).
//! - [`problem`]: the groove problem as an `optim::Problem`, true model or surrogate.
//! - [`pipeline`]: LHS → sensitivity → surrogate → NSGA-II → verification → comparison.

pub mod metrics;
pub mod pipeline;
pub mod problem;
pub mod variables;

pub use metrics::{evaluate_metrics, DesignMetrics, ObjectiveSettings};
pub use pipeline::*;
pub use problem::{GrooveProblem, Stage};
pub use variables::{GrooveBounds, GrooveVector, VARIABLE_NAMES};
