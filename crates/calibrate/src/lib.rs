//! Calibration of the drag-torque engine to a rig: fits the coefficients no drawing gives
//! (pumping coefficient, unbalance, contact friction, contact angle, the oil's viscosity at
//! the temperature the rig did not control) to measured drag curves, with standard errors.
//!
//! Pure, synchronous and deterministic: plain structs in, plain structs out, no I/O, no async.
//! The engine works in SI; parameter values are in the unit their names carry
//! (`wobble_mrad`, `contact_angle_deg`), converted once in [`Parameter::apply`].
//!
//! # Problem
//! One or more [`Experiment`]s from the same rig, each an engine [`Design`](wetclutch_engine::Design)
//! and its measured points (speed, torque, optional weight), share the fitted
//! [`Parameter`]s. The fit minimises the weighted sum of squared **relative** residuals
//! r_i = √w_i·(T_model(n_i) − T_meas,i)/T_meas,i over bounds: a transducer's error is a
//! fraction of its reading, and the curve spans a decade of torque, so weights 1/T² are the
//! maximum-likelihood choice for multiplicative noise (see `residuals`; torques below 1 % of a
//! curve's largest are taken relative to that floor).
//!
//! # Method
//! 1. **Global start** (`global`): the start (given, or the first experiment's design values)
//!    and a small optimal Latin hypercube over the bounds (4 points per parameter, at least 8;
//!    `wetclutch_optim::optimal_latin_hypercube`, seeded), all evaluated in one parallel batch
//!    and ranked by their sum of squares.
//! 2. **Local fits** (`local`): Levenberg–Marquardt (the `levenberg-marquardt` crate, MINPACK's
//!    `lmder` algorithm) from the best `local_starts` candidates (default 2); the best optimum
//!    wins. Bounds by the smooth sine transformation of MINUIT (`bounds`): the solver is
//!    unconstrained in an internal variable whose image is the bounded interval, so no step
//!    ever leaves the bounds and no projection kinks the objective.
//! 3. **Jacobians by finite differences on the engine** (`jacobian`): forward differences with
//!    relative step 10⁻⁴ (near √ of the engine's relative noise, measured at about 10⁻¹⁰),
//!    backwards at an upper bound.
//! 4. **Uncertainty** (`uncertainty`): Cov = s²·(JᵀJ)⁻¹ from a fresh Jacobian at the optimum,
//!    in the parameters' units, with s² = RSS/(n − p); standard errors, the correlation matrix,
//!    and warnings for parameters the data cannot identify (sensitivity across the whole range
//!    below 0.1 %, a standard error wider than half the range, or |correlation| > 0.95).
//! 5. **Curves**: the fitted model at every measured speed (per-point residuals, RMS per
//!    experiment) and on an even grid for plotting.
//!
//! # Jumps of the drag curve
//! The model is not smooth in its parameters at every speed: contact starts (the collision
//! torque sets in, docs/model.md §5.3), and at the rupture fold the film aerates and the viscous
//! torque jumps (§4), with a narrow contact band just below it (§5.3 step 4). A finite
//! difference across such an edge is the jump divided by the step, orders of magnitude off.
//! The fit copes in two ways:
//! - Every engine evaluation carries the point's regime (film full / ruptured / aerated,
//!   contact or not). Where a finite-difference step changes a point's regime, that entry is
//!   taken on the other side of the base point, on the branch the point is on; if both sides
//!   change (a band narrower than two steps), the entry is 0, so the point does not steer
//!   that parameter's step. The residuals always contain every point, so a trial step that
//!   moves a point across an edge is judged by its real effect, and the trust region shrinks.
//! - The global start spreads candidates over the bounds, so that the local fits start in the
//!   basin of the right branch rather than at the edge of a wrong one.
//!
//! A measured point very close to an edge still pins the optimum: the sum of squares jumps
//! there, and the optimum may sit on the edge. The per-point residuals show such a point, and
//! a zero weight removes it. The counts of one-sided and excluded entries at the optimum are
//! in [`CalibrationResult::jacobian`].
//!
//! # Parallelism and determinism
//! Engine evaluations of a batch (all candidates of the global start, all columns of a
//! Jacobian) run on the current rayon pool, one job per speed point, collected in order; all
//! reductions are serial. The same request gives bit-identical results on any number of
//! threads. Progress and cancellation go through a [`CalibrationObserver`], polled before
//! every engine evaluation.
//!
//! Module map:
//! - [`parameter`]: the fittable coefficients, their units, default bounds and fields.
//! - [`request`]: experiments, measurements, parameter specs and options.
//! - `validate`: the request checked field by field into the problem.
//! - `model`: parallel per-point engine evaluations and each point's regime.
//! - `residuals`: the weighted relative residuals.
//! - `bounds`: the sine transformation.
//! - `jacobian`: regime-aware finite differences.
//! - `global`, `local`: the Latin hypercube start and Levenberg–Marquardt.
//! - `uncertainty`: standard errors, correlations, identifiability.
//! - [`result`]: the serialisable result and the fitted designs.
//!
//! Feature `schema`: OpenAPI schemas (utoipa) of the result types the service serves as they
//! are, as `wetclutch-groove` does for its own.

mod bounds;
mod calibrate;
pub mod error;
mod global;
mod jacobian;
mod local;
mod model;
pub mod observer;
pub mod parameter;
pub mod request;
mod residuals;
pub mod result;
mod uncertainty;
mod validate;

pub use calibrate::{calibrate, validate};
pub use error::{CalibrationError, FieldError};
pub use model::{FilmState, Regime};
pub use observer::{CalibrationObserver, Stage};
pub use parameter::{apply_all, Parameter};
pub use request::{CalibrationOptions, CalibrationRequest, Experiment, Measurement, ParameterSpec};
pub use result::{
    CalibrationResult, Candidate, Convergence, CurvePoint, ExperimentFit, FittedParameter,
    JacobianDiagnostics, LocalFitRecord, PointFit, ResidualSummary, Warning, WarningKind,
    POOR_FIT_RELATIVE_RESIDUAL,
};
pub use uncertainty::{CORRELATION_THRESHOLD, SENSITIVITY_THRESHOLD};
