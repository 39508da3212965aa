//! General numerics used by the physics modules, kept apart from the physics (one solver per
//! file, each with its reference).
//!
//! - [`eigen`]: eigenvalues of small dense real matrices (balancing, Hessenberg, Francis QR).
//! - [`ode`]: adaptive Dormand–Prince 5(4).
//! - [`rosenbrock`]: adaptive linearly implicit RODAS3 (L-stable), and its replay with derivatives.
//! - [`roots`]: Brent's bracketed root finder.
//! - [`shooting`]: periodic solutions by Newton shooting on the period map.

pub mod eigen;
pub mod ode;
pub mod roots;
pub mod rosenbrock;
pub mod shooting;
