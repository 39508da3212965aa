//! The drag FMU's library (MODEL.md §11): a drag map as an interpolation table ([`DragTable`]),
//! its text in the FMU's `resources/`, the FMU's variables, and the FMI 2.0 co-simulation C
//! interface that the `wetclutch_drag` shared library exports. Std only, so the service's build
//! compiles it into the FMU's binary in seconds.

pub mod fmi2;
pub mod resource;
pub mod table;
pub mod variables;

pub use resource::fingerprint;
pub use table::{celsius_to_k, l_min_to_m3_s, rpm_to_rad_s, DragTable, Output, TableError};
