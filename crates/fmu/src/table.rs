//! The drag map as an interpolation table (MODEL.md §11): axes in the map's units (rpm, °C,
//! L/min), values on the grid, and the FMU's evaluation in SI units. Pure: no I/O.

use std::f64::consts::PI;
use std::fmt;

/// A drag map on its grid. Slices are ordered temperature outer, flow inner: slice
/// `k = i_t * n_f + i_f`, grid value `k * n_s + i_s` (n_f counted as 1 without a flow axis).
#[derive(Debug, Clone, PartialEq)]
pub struct DragTable {
    /// Relative speeds, strictly increasing, > 0 [rpm].
    pub speeds_rpm: Vec<f64>,
    /// Oil temperatures, strictly increasing, at least one [°C].
    pub temperatures_c: Vec<f64>,
    /// Supply flows, strictly increasing; empty: no flow axis (the design's own flow) [L/min].
    pub flows_l_min: Vec<f64>,
    /// Drag torque T at each grid point, flat index as above [N·m].
    pub torque_nm: Vec<f64>,
    /// Power loss at each grid point [W].
    pub power_loss_w: Vec<f64>,
    /// Whether the plates rub at each grid point.
    pub in_contact: Vec<bool>,
}

/// The FMU's outputs for one set of inputs (MODEL.md §11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Drag torque, odd in the speed [N·m].
    pub drag_torque_nm: f64,
    /// Power loss, even in the speed [W].
    pub power_loss_w: f64,
    /// The contact flag of the grid point at the interval's lower corner.
    pub in_contact: bool,
    /// True when an input lay outside the grid and was clamped to its edge.
    pub out_of_range: bool,
}

/// What is wrong with a table, naming the field.
#[derive(Debug, Clone, PartialEq)]
pub enum TableError {
    /// An axis that needs at least one value has none.
    Empty { field: &'static str },
    /// `field[index]` is not greater than the value before it.
    NotIncreasing { field: &'static str, index: usize },
    /// `field[index]` is NaN or infinite.
    NonFinite { field: &'static str, index: usize },
    /// `field[index]` must be greater than 0.
    NotPositive { field: &'static str, index: usize },
    /// `field` has `actual` values where the axes give `expected`.
    Size {
        field: &'static str,
        expected: usize,
        actual: usize,
    },
    /// The resource text is malformed at `line` (1-based).
    Resource { line: usize, message: String },
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TableError::Empty { field } => write!(f, "{field}: must have at least one value"),
            TableError::NotIncreasing { field, index } => {
                write!(
                    f,
                    "{field}[{index}]: must be greater than the value before it"
                )
            }
            TableError::NonFinite { field, index } => write!(f, "{field}[{index}]: must be finite"),
            TableError::NotPositive { field, index } => {
                write!(f, "{field}[{index}]: must be greater than 0")
            }
            TableError::Size {
                field,
                expected,
                actual,
            } => write!(
                f,
                "{field}: has {actual} values, the axes give {expected} grid points"
            ),
            TableError::Resource { line, message } => write!(f, "line {line}: {message}"),
        }
    }
}

impl std::error::Error for TableError {}

/// rpm → rad/s, the FMU's speed unit: `rpm * π / 30` (this expression exactly, so that a tool
/// computing the grid speeds the same way lands on them bit for bit).
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * PI / 30.0
}

/// °C → K, the FMU's temperature unit.
pub fn celsius_to_k(c: f64) -> f64 {
    c + 273.15
}

/// L/min → m³/s, the FMU's flow unit.
pub fn l_min_to_m3_s(l_min: f64) -> f64 {
    l_min / 60_000.0
}

/// Where `x` lies on an axis whose SI values are `si(axis[i])`: the lower index `i`, the weight
/// `w` of index `i + 1` (0 when the axis has one value), and whether `x` was outside and clamped.
/// NaN counts as outside and clamps to the lower edge.
#[derive(Debug, Clone, Copy)]
struct Cell {
    lower: usize,
    weight: f64,
    clamped: bool,
}

impl Cell {
    fn locate(axis: &[f64], si: fn(f64) -> f64, x: f64) -> Cell {
        let n = axis.len();
        let first = si(axis[0]);
        if n == 1 {
            return Cell {
                lower: 0,
                weight: 0.0,
                clamped: x != first,
            };
        }
        let last = si(axis[n - 1]);
        if x.is_nan() || x <= first {
            return Cell {
                lower: 0,
                weight: 0.0,
                clamped: x != first,
            };
        }
        if x >= last {
            return Cell {
                lower: n - 2,
                weight: 1.0,
                clamped: x != last,
            };
        }
        // first < x < last: the interval [axis[j-1], axis[j]) that holds x.
        let j = axis.partition_point(|&g| si(g) <= x);
        let (a, b) = (si(axis[j - 1]), si(axis[j]));
        Cell {
            lower: j - 1,
            weight: (x - a) / (b - a),
            clamped: false,
        }
    }

    /// The index of the upper corner (the lower one on a one-value axis).
    fn upper(&self, n: usize) -> usize {
        (self.lower + 1).min(n - 1)
    }

    /// The grid index whose contact flag holds here: the lower corner, or the upper one when
    /// `x` sits on it (exact at grid points).
    fn flag_index(&self) -> usize {
        if self.weight == 1.0 {
            self.lower + 1
        } else {
            self.lower
        }
    }
}

/// `(1 − w)·a + w·b`: exactly `a` at w = 0 and exactly `b` at w = 1.
fn lerp(a: f64, b: f64, w: f64) -> f64 {
    (1.0 - w) * a + w * b
}

impl DragTable {
    /// The number of supply flows, 1 without a flow axis.
    pub fn flow_count(&self) -> usize {
        self.flows_l_min.len().max(1)
    }

    /// The number of grid points, n_s · n_t · n_f.
    pub fn grid_len(&self) -> usize {
        self.speeds_rpm.len() * self.temperatures_c.len() * self.flow_count()
    }

    /// The flat index of a grid point (see [`DragTable`]).
    pub fn index(&self, i_s: usize, i_t: usize, i_f: usize) -> usize {
        (i_t * self.flow_count() + i_f) * self.speeds_rpm.len() + i_s
    }

    /// Checks the axes (finite, strictly increasing, speeds > 0, speeds and temperatures not
    /// empty) and that each value column has one value per grid point and is finite.
    pub fn validate(&self) -> Result<(), TableError> {
        check_axis("speeds_rpm", &self.speeds_rpm, true)?;
        check_axis("temperatures_c", &self.temperatures_c, true)?;
        check_axis("flows_l_min", &self.flows_l_min, false)?;
        if let Some(index) = self.speeds_rpm.iter().position(|&v| v <= 0.0) {
            return Err(TableError::NotPositive {
                field: "speeds_rpm",
                index,
            });
        }
        let expected = self.grid_len();
        for (field, actual) in [
            ("torque_nm", self.torque_nm.len()),
            ("power_loss_w", self.power_loss_w.len()),
            ("in_contact", self.in_contact.len()),
        ] {
            if actual != expected {
                return Err(TableError::Size {
                    field,
                    expected,
                    actual,
                });
            }
        }
        for (field, values) in [
            ("torque_nm", &self.torque_nm),
            ("power_loss_w", &self.power_loss_w),
        ] {
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(TableError::NonFinite { field, index });
            }
        }
        Ok(())
    }

    /// The FMU's outputs at relative speed `speed_rad_s` [rad/s], oil temperature
    /// `oil_temperature_k` [K] and supply flow `supply_flow_m3_s` [m³/s] (ignored without a
    /// flow axis), MODEL.md §11: bilinear in (speed, temperature), trilinear with flow, exact at
    /// grid points; inputs outside the grid are clamped to its edge and flag `out_of_range`.
    /// T(−ω) = −T(ω); the power loss and the contact flag are even in ω. The grid starts above
    /// 0 rpm, so |ω| below the lowest speed is clamped to it, except ω = 0, where oddness
    /// forces T = 0 (and the power loss T·ω is 0).
    ///
    /// The table must have passed [`DragTable::validate`]: the indexing relies on its sizes.
    pub fn evaluate(
        &self,
        speed_rad_s: f64,
        oil_temperature_k: f64,
        supply_flow_m3_s: f64,
    ) -> Output {
        let s = Cell::locate(&self.speeds_rpm, rpm_to_rad_s, speed_rad_s.abs());
        let t = Cell::locate(&self.temperatures_c, celsius_to_k, oil_temperature_k);
        let f = if self.flows_l_min.is_empty() {
            Cell {
                lower: 0,
                weight: 0.0,
                clamped: false,
            }
        } else {
            Cell::locate(&self.flows_l_min, l_min_to_m3_s, supply_flow_m3_s)
        };
        let (n_s, n_t, n_f) = (
            self.speeds_rpm.len(),
            self.temperatures_c.len(),
            self.flow_count(),
        );
        let corners = |values: &[f64]| {
            let at = |i_t: usize, i_f: usize| {
                lerp(
                    values[self.index(s.lower, i_t, i_f)],
                    values[self.index(s.upper(n_s), i_t, i_f)],
                    s.weight,
                )
            };
            let along_t = |i_f: usize| lerp(at(t.lower, i_f), at(t.upper(n_t), i_f), t.weight);
            lerp(along_t(f.lower), along_t(f.upper(n_f)), f.weight)
        };
        let out_of_range = s.clamped || t.clamped || f.clamped;
        if speed_rad_s == 0.0 {
            return Output {
                drag_torque_nm: 0.0,
                power_loss_w: 0.0,
                in_contact: false,
                out_of_range,
            };
        }
        let torque = corners(&self.torque_nm);
        Output {
            drag_torque_nm: if speed_rad_s < 0.0 { -torque } else { torque },
            power_loss_w: corners(&self.power_loss_w),
            in_contact: self.in_contact[self.index(s.flag_index(), t.flag_index(), f.flag_index())],
            out_of_range,
        }
    }
}

/// Finite, strictly increasing, and (when `required`) not empty.
fn check_axis(field: &'static str, axis: &[f64], required: bool) -> Result<(), TableError> {
    if required && axis.is_empty() {
        return Err(TableError::Empty { field });
    }
    if let Some(index) = axis.iter().position(|v| !v.is_finite()) {
        return Err(TableError::NonFinite { field, index });
    }
    if let Some(index) = (1..axis.len()).find(|&i| axis[i] <= axis[i - 1]) {
        return Err(TableError::NotIncreasing { field, index });
    }
    Ok(())
}
