//! General numerics used by the physics modules, kept apart from the physics (one solver per
//! file, each with its reference).
//!
//! - [`eigen`]: eigenvalues of small dense real matrices (balancing, Hessenberg, Francis QR).
//! - [`ode`]: adaptive Dormand–Prince 5(4).
//! - [`roots`]: Brent's bracketed root finder.

pub mod eigen;
pub mod ode;
pub mod roots;
