//! The speeds of a sweep: a range `from_rpm..=to_rpm` in `step_rpm` steps, or an explicit list.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::ranges::field_range;
use super::validate::Errors;
use super::FieldError;

/// At most this many speed points per sweep.
pub const MAX_SPEED_POINTS: usize = 10_000;

/// The default sweep grid of docs/model.md §8: 100…6000 rpm in 100 rpm steps.
pub const DEFAULT_RANGE: SpeedRange = SpeedRange {
    from_rpm: 100.0,
    to_rpm: 6000.0,
    step_rpm: 100.0,
};

/// A uniform speed grid [rpm], both ends included when `to_rpm − from_rpm` is a multiple of
/// `step_rpm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpeedRange {
    pub from_rpm: f64,
    pub to_rpm: f64,
    pub step_rpm: f64,
}

/// Either a range or an explicit list of speeds [rpm].
#[derive(Debug, Clone, PartialEq)]
pub enum SpeedSpec {
    Range(SpeedRange),
    List(Vec<f64>),
}

/// How the speed fields are called where they come from, for errors that name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpeedFieldNames {
    pub from: &'static str,
    pub to: &'static str,
    pub step: &'static str,
    pub list: &'static str,
}

impl SpeedFieldNames {
    /// The request's fields.
    pub const REQUEST: SpeedFieldNames = SpeedFieldNames {
        from: "from_rpm",
        to: "to_rpm",
        step: "step_rpm",
        list: "speeds_rpm",
    };
    /// The command line's flags.
    pub const FLAGS: SpeedFieldNames = SpeedFieldNames {
        from: "--from-rpm",
        to: "--to-rpm",
        step: "--step-rpm",
        list: "--speeds-rpm",
    };
}

impl SpeedSpec {
    /// Builds the speed spec from the optional request fields (names as in the request), and
    /// checks it: finite, positive, at most 100 000 rpm, at most 10 000 points, no duplicates.
    pub fn from_parts(
        from_rpm: Option<f64>,
        to_rpm: Option<f64>,
        step_rpm: Option<f64>,
        speeds_rpm: Option<&[f64]>,
    ) -> Result<SpeedSpec, Vec<FieldError>> {
        Self::from_named_parts(
            from_rpm,
            to_rpm,
            step_rpm,
            speeds_rpm,
            SpeedFieldNames::REQUEST,
        )
    }

    /// [`Self::from_parts`] with errors that name the fields as `names` does.
    pub fn from_named_parts(
        from_rpm: Option<f64>,
        to_rpm: Option<f64>,
        step_rpm: Option<f64>,
        speeds_rpm: Option<&[f64]>,
        names: SpeedFieldNames,
    ) -> Result<SpeedSpec, Vec<FieldError>> {
        let n = names;
        let mut e = Errors::default();
        let any_range = from_rpm.is_some() || to_rpm.is_some() || step_rpm.is_some();
        if let Some(list) = speeds_rpm {
            if any_range {
                for (name, v) in [(n.from, from_rpm), (n.to, to_rpm), (n.step, step_rpm)] {
                    if v.is_some() {
                        e.push(
                            name,
                            format!(
                                "give either {} or {}/{}/{}, not both",
                                n.list, n.from, n.to, n.step
                            ),
                        );
                    }
                }
                return Err(e.0);
            }
            if list.is_empty() {
                e.push(n.list, "must not be empty");
            } else if list.len() > MAX_SPEED_POINTS {
                e.push(
                    n.list,
                    format!("at most {MAX_SPEED_POINTS} speeds, got {}", list.len()),
                );
            } else {
                for (i, &v) in list.iter().enumerate() {
                    e.number(
                        &format!("{}[{i}]", n.list),
                        v,
                        field_range!(Sweep, "speeds_rpm"),
                    );
                }
                if e.0.is_empty() {
                    let mut sorted: Vec<(f64, usize)> = list.iter().copied().zip(0..).collect();
                    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
                    if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
                        e.push(
                            format!("{}[{}]", n.list, w[0].1.max(w[1].1)),
                            "duplicate speed",
                        );
                    }
                }
            }
            return if e.0.is_empty() {
                Ok(SpeedSpec::List(list.to_vec()))
            } else {
                Err(e.0)
            };
        }
        let r = SpeedRange {
            from_rpm: from_rpm.unwrap_or(DEFAULT_RANGE.from_rpm),
            to_rpm: to_rpm.unwrap_or(DEFAULT_RANGE.to_rpm),
            step_rpm: step_rpm.unwrap_or(DEFAULT_RANGE.step_rpm),
        };
        let from_ok = e.number(n.from, r.from_rpm, field_range!(Sweep, "from_rpm"));
        let to_ok = e.number(n.to, r.to_rpm, field_range!(Sweep, "to_rpm"));
        let step_ok = e.number(n.step, r.step_rpm, field_range!(Sweep, "step_rpm"));
        if from_ok && to_ok && r.to_rpm < r.from_rpm {
            e.push(n.to, format!("must not be less than {}", n.from));
        }
        if e.0.is_empty() && from_ok && to_ok && step_ok {
            let n = range_len(&r);
            if n > MAX_SPEED_POINTS as f64 {
                e.push(
                    names.step,
                    format!("the range has {n} points; at most {MAX_SPEED_POINTS} are allowed"),
                );
            }
        }
        if e.0.is_empty() {
            Ok(SpeedSpec::Range(r))
        } else {
            Err(e.0)
        }
    }

    /// The speeds [rpm], computed as `from + i·step` (no accumulated rounding).
    pub fn speeds(&self) -> Vec<f64> {
        match self {
            SpeedSpec::List(v) => v.clone(),
            SpeedSpec::Range(r) => {
                let n = range_len(r) as usize;
                (0..n).map(|i| r.from_rpm + i as f64 * r.step_rpm).collect()
            }
        }
    }
}

/// Number of points of a range, counting `to_rpm` when it lies on the grid to 1e-9 steps.
fn range_len(r: &SpeedRange) -> f64 {
    ((r.to_rpm - r.from_rpm) / r.step_rpm + 1e-9).floor() + 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_grid_has_sixty_points() {
        let s = SpeedSpec::from_parts(None, None, None, None)
            .unwrap()
            .speeds();
        assert_eq!(s.len(), 60);
        assert_eq!(s[0], 100.0);
        assert_eq!(s[59], 6000.0);
    }

    #[test]
    fn reversed_and_oversized_ranges_are_rejected() {
        let e = SpeedSpec::from_parts(Some(500.0), Some(100.0), Some(10.0), None).unwrap_err();
        assert_eq!(e[0].field, "to_rpm");
        let e = SpeedSpec::from_parts(Some(1.0), Some(100_000.0), Some(1.0), None).unwrap_err();
        assert_eq!(e[0].field, "step_rpm");
        let e = SpeedSpec::from_parts(Some(1.0), Some(100.0), Some(0.0), None).unwrap_err();
        assert_eq!(e[0].field, "step_rpm");
    }

    #[test]
    fn list_checks_each_speed() {
        let e = SpeedSpec::from_parts(None, None, None, Some(&[100.0, -5.0])).unwrap_err();
        assert_eq!(e[0].field, "speeds_rpm[1]");
        let e = SpeedSpec::from_parts(None, None, None, Some(&[100.0, 200.0, 100.0])).unwrap_err();
        assert_eq!(e[0].field, "speeds_rpm[2]");
        let e = SpeedSpec::from_parts(None, None, None, Some(&[])).unwrap_err();
        assert_eq!(e[0].field, "speeds_rpm");
    }
}
