//! Groove geometry of the friction plate (docs/model.md §2, paper §4.1): the five-node profile, its
//! natural-spline centreline θ_c(r), the local groove angle β(r), the circumferential groove
//! fraction γ(r), the contact-area coefficient ψ, and the optimisation constraints.

use crate::design::{Grooves, InitialProfile};
use crate::error::DesignError;
use crate::spline::{NaturalSpline, SplineError};
use std::f64::consts::{PI, TAU};

/// Samples used to find the extremes of γ and |β| along the groove (the spline is smooth,
/// so a dense sample plus the nodes is ample).
const EXTREME_SAMPLES: usize = 400;
/// Simpson intervals for ψ (exact for radial grooves, converged far below 1e-9 otherwise).
const PSI_INTERVALS: usize = 512;

/// Local groove quantities at one radius (docs/model.md §2). In the dam, γ = 0 and β is irrelevant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveLocal {
    /// γ(r) = N_g·w_g / (2π·r·cos β).
    pub fraction: f64,
    pub sin_beta: f64,
    pub cos_beta: f64,
}

impl GrooveLocal {
    /// A land with no groove (smooth plate or dam).
    pub const LAND: Self = Self {
        fraction: 0.0,
        sin_beta: 0.0,
        cos_beta: 1.0,
    };
}

/// The groove pattern of a friction plate, ready to be evaluated at any radius.
#[derive(Debug, Clone, PartialEq)]
pub struct GrooveShape {
    count: f64,
    pub depth_m: f64,
    width_m: f64,
    inner_radius_m: f64,
    /// r_g, the groove root; γ = 0 for r < r_g.
    pub root_radius_m: f64,
    outer_radius_m: f64,
    centreline: NaturalSpline,
}

/// Limits of the optimisation constraints (docs/model.md §2, paper §4.2 (2)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveLimits {
    pub contact_area_min: f64,
    pub contact_area_max: f64,
    pub groove_fraction_max: f64,
    pub groove_angle_max_rad: f64,
}

impl Default for GrooveLimits {
    fn default() -> Self {
        Self {
            contact_area_min: 0.60,
            contact_area_max: 0.90,
            groove_fraction_max: 0.9,
            groove_angle_max_rad: 80f64.to_radians(),
        }
    }
}

/// One optimisation constraint: its value, and by how much the limit is exceeded (0 = met).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintValue {
    pub name: &'static str,
    pub value: f64,
    pub limit: f64,
    pub violation: f64,
}

impl GrooveShape {
    /// Builds the centreline of docs/model.md §2 for a pack of radii `r_i < r_o`. Rejects a design
    /// whose formulas break (γ ≥ 1 somewhere, a general curve not covering [r_g, r_o], …).
    pub fn new(g: &Grooves, r_i: f64, r_o: f64) -> Result<Self, DesignError> {
        let shape = Self::geometry_only(g, r_i, r_o)?;
        let (gamma_max, r_at) = shape.max_fraction();
        if gamma_max >= 1.0 {
            return Err(DesignError::new(
                "grooves.width_mm",
                format!(
                    "grooves cover the whole circumference (γ = {gamma_max:.3} ≥ 1 at r = {:.2} mm); use fewer or narrower grooves",
                    r_at * 1e3
                ),
            ));
        }
        Ok(shape)
    }

    /// The centreline alone, without the γ < 1 check that the flow model needs: the
    /// optimiser uses it to grade an overlapping design by its constraint violations.
    pub fn geometry_only(g: &Grooves, r_i: f64, r_o: f64) -> Result<Self, DesignError> {
        if g.count == 0 {
            return Err(DesignError::new("grooves.count", "must be at least 1"));
        }
        positive_finite(g.depth_m, "grooves.depth_mm")?;
        positive_finite(g.width_m, "grooves.width_mm")?;
        if !(g.dam_ratio.is_finite() && (0.0..1.0).contains(&g.dam_ratio)) {
            return Err(DesignError::new("grooves.dam_ratio", "must be in [0, 1)"));
        }
        if g.offsets_rad.iter().any(|o| !o.is_finite()) {
            return Err(DesignError::new(
                "grooves.profile.offsets_deg",
                "must be finite",
            ));
        }
        let r_g = r_i + g.dam_ratio * (r_o - r_i);
        let initial = initial_profile(&g.initial, r_g, r_o)?;
        // Profile nodes r_k = r_g + k(r_o − r_g)/4; node 0 is the root, nodes 1..4 offset.
        let nodes: Vec<(f64, f64)> = (0..5)
            .map(|k| {
                let r = if k == 4 {
                    r_o
                } else {
                    r_g + k as f64 * (r_o - r_g) / 4.0
                };
                let offset = if k == 0 { 0.0 } else { g.offsets_rad[k - 1] };
                (r, initial(r) + offset)
            })
            .collect();
        let centreline = NaturalSpline::new(&nodes)
            .map_err(|_| DesignError::new("grooves.dam_ratio", "leaves no room for the groove"))?;
        Ok(Self {
            count: f64::from(g.count),
            depth_m: g.depth_m,
            width_m: g.width_m,
            inner_radius_m: r_i,
            root_radius_m: r_g,
            outer_radius_m: r_o,
            centreline,
        })
    }

    /// β(r) = atan(r·dθ_c/dr), positive leaning toward +θ as r grows (docs/model.md §2).
    pub fn angle_rad(&self, r: f64) -> f64 {
        (r * self.centreline.value_and_slope(r).1).atan()
    }

    /// Centreline angle θ_c(r) [rad].
    pub fn centreline_rad(&self, r: f64) -> f64 {
        self.centreline.value(r)
    }

    /// γ, sin β and cos β at `r` (docs/model.md §2); a land in the dam r < r_g.
    pub fn local(&self, r: f64) -> GrooveLocal {
        if r < self.root_radius_m {
            return GrooveLocal::LAND;
        }
        let tan_beta = r * self.centreline.value_and_slope(r).1;
        let secant = (1.0 + tan_beta * tan_beta).sqrt();
        GrooveLocal {
            fraction: self.count * self.width_m * secant / (TAU * r),
            sin_beta: tan_beta / secant,
            cos_beta: 1.0 / secant,
        }
    }

    /// ψ = 1 − ∫γ·2πr dr / (π(r_o² − r_i²)) (docs/model.md §2), by composite Simpson on [r_g, r_o].
    pub fn contact_area_coefficient(&self) -> f64 {
        let (a, b) = (self.root_radius_m, self.outer_radius_m);
        let step = (b - a) / PSI_INTERVALS as f64;
        // γ·2πr = N_g·w_g / cos β.
        let grooved = |r: f64| self.local(r).fraction * TAU * r;
        let mut sum = grooved(a) + grooved(b);
        for k in 1..PSI_INTERVALS {
            let weight = if k % 2 == 1 { 4.0 } else { 2.0 };
            sum += weight * grooved(a + k as f64 * step);
        }
        let area = PI * (b * b - self.inner_radius_m * self.inner_radius_m);
        1.0 - sum * step / 3.0 / area
    }

    fn samples(&self) -> impl Iterator<Item = f64> + '_ {
        let (a, b) = (self.root_radius_m, self.outer_radius_m);
        (0..=EXTREME_SAMPLES).map(move |k| a + (b - a) * k as f64 / EXTREME_SAMPLES as f64)
    }

    /// Largest γ along the groove and where it occurs.
    pub fn max_fraction(&self) -> (f64, f64) {
        self.samples().map(|r| (self.local(r).fraction, r)).fold(
            (0.0, self.root_radius_m),
            |best, s| if s.0 > best.0 { s } else { best },
        )
    }

    /// Largest |β| along the groove [rad].
    pub fn max_abs_angle_rad(&self) -> f64 {
        self.samples()
            .map(|r| self.angle_rad(r).abs())
            .fold(0.0, f64::max)
    }

    /// The optimisation constraints of docs/model.md §2 with their violations (0 when met).
    pub fn constraints(&self, limits: &GrooveLimits) -> Vec<ConstraintValue> {
        let psi = self.contact_area_coefficient();
        let gamma = self.max_fraction().0;
        let beta = self.max_abs_angle_rad();
        vec![
            ConstraintValue {
                name: "contact_area_min",
                value: psi,
                limit: limits.contact_area_min,
                violation: (limits.contact_area_min - psi).max(0.0),
            },
            ConstraintValue {
                name: "contact_area_max",
                value: psi,
                limit: limits.contact_area_max,
                violation: (psi - limits.contact_area_max).max(0.0),
            },
            ConstraintValue {
                name: "groove_fraction_max",
                value: gamma,
                limit: limits.groove_fraction_max,
                violation: (gamma - limits.groove_fraction_max).max(0.0),
            },
            ConstraintValue {
                name: "groove_angle_max",
                value: beta,
                limit: limits.groove_angle_max_rad,
                violation: (beta - limits.groove_angle_max_rad).max(0.0),
            },
        ]
    }
}

fn positive_finite(value: f64, field: &str) -> Result<(), DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DesignError::new(field, "must be a positive finite number"))
    }
}

/// The initial profile θ⁰(r) as a function (docs/model.md §2).
fn initial_profile(
    initial: &InitialProfile,
    r_g: f64,
    r_o: f64,
) -> Result<Box<dyn Fn(f64) -> f64>, DesignError> {
    const FIELD: &str = "grooves.profile.initial";
    match initial {
        InitialProfile::Radial => Ok(Box::new(|_| 0.0)),
        InitialProfile::Spiral70 => {
            let lead = 70f64.to_radians().tan();
            Ok(Box::new(move |r: f64| -lead * (r / r_g).ln()))
        }
        InitialProfile::Nodes(nodes) => {
            let spline = NaturalSpline::new(nodes).map_err(|e| {
                DesignError::new(
                    FIELD,
                    match e {
                        SplineError::TooFewNodes => "needs at least two [r_mm, theta_deg] nodes",
                        SplineError::NotIncreasing => "node radii must be strictly increasing",
                        SplineError::NonFinite => "node values must be finite",
                    },
                )
            })?;
            let (lo, hi) = spline.domain();
            let slack = 1e-9 * r_o;
            if lo > r_g + slack || hi < r_o - slack {
                return Err(DesignError::new(
                    FIELD,
                    format!(
                        "nodes span {:.3}..{:.3} mm but must cover the groove from r_g = {:.3} to r_o = {:.3} mm",
                        lo * 1e3,
                        hi * 1e3,
                        r_g * 1e3,
                        r_o * 1e3
                    ),
                ));
            }
            Ok(Box::new(move |r| spline.value(r)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Grooves;

    const R_I: f64 = 0.070;
    const R_O: f64 = 0.100;

    #[test]
    fn radial_groove_fraction_and_contact_area_match_closed_forms() {
        let g = Grooves {
            dam_ratio: 0.2,
            ..Grooves::radial()
        };
        let s = GrooveShape::new(&g, R_I, R_O).unwrap();
        let r_g = R_I + 0.2 * (R_O - R_I);
        for r in [0.075, 0.08, 0.09, 0.1] {
            let expected = if r < r_g {
                0.0
            } else {
                18.0 * 3e-3 / (TAU * r)
            };
            assert!((s.local(r).fraction - expected).abs() < 1e-14, "r = {r}");
            assert!(s.angle_rad(r).abs() < 1e-15);
        }
        let psi = 1.0 - 18.0 * 3e-3 * (R_O - r_g) / (PI * (R_O * R_O - R_I * R_I));
        assert!((s.contact_area_coefficient() - psi).abs() < 1e-12);
    }

    #[test]
    fn spiral70_leans_back_near_seventy_degrees() {
        let s = GrooveShape::new(&Grooves::spiral70(), R_I, R_O).unwrap();
        for k in 0..=20 {
            let r = R_I + (R_O - R_I) * k as f64 / 20.0;
            let beta = s.angle_rad(r).to_degrees();
            assert!((-70.5..=-69.3).contains(&beta), "β({r}) = {beta}");
        }
        // γ = N w/(2πr cos β) and ψ integrates N w / cos β.
        let l = s.local(0.085);
        let expected = 18.0 * 3e-3 / (TAU * 0.085 * l.cos_beta);
        assert!((l.fraction - expected).abs() < 1e-14);
        assert!(l.sin_beta < 0.0);
    }

    #[test]
    fn offsets_move_nodes_and_general_curves_are_sampled() {
        let mut g = Grooves::radial();
        g.offsets_rad = [0.1, 0.2, 0.15, -0.05];
        let s = GrooveShape::new(&g, R_I, R_O).unwrap();
        assert!((s.centreline_rad(R_O) + 0.05).abs() < 1e-14);
        assert!(s.centreline_rad(R_I).abs() < 1e-14);
        // A general curve that is a straight line in (r, θ) reproduces the same line.
        let line = InitialProfile::Nodes(vec![(0.06, -0.2), (0.11, 0.3)]);
        let s = GrooveShape::new(
            &Grooves {
                initial: line,
                ..Grooves::radial()
            },
            R_I,
            R_O,
        )
        .unwrap();
        let theta = |r: f64| -0.2 + (r - 0.06) * 10.0;
        assert!((s.centreline_rad(0.085) - theta(0.085)).abs() < 1e-12);
        assert!((s.angle_rad(0.085) - (0.085f64 * 10.0).atan()).abs() < 1e-12);
    }

    #[test]
    fn rejects_broken_designs_with_named_fields() {
        let wide = Grooves {
            count: 200,
            width_m: 4e-3,
            ..Grooves::radial()
        };
        assert_eq!(
            GrooveShape::new(&wide, R_I, R_O).unwrap_err().field,
            "grooves.width_mm"
        );
        let short = Grooves {
            initial: InitialProfile::Nodes(vec![(0.08, 0.0), (0.1, 0.1)]),
            ..Grooves::radial()
        };
        assert_eq!(
            GrooveShape::new(&short, R_I, R_O).unwrap_err().field,
            "grooves.profile.initial"
        );
        let dam = Grooves {
            dam_ratio: 1.0,
            ..Grooves::radial()
        };
        assert_eq!(
            GrooveShape::new(&dam, R_I, R_O).unwrap_err().field,
            "grooves.dam_ratio"
        );
        let depth = Grooves {
            depth_m: f64::NAN,
            ..Grooves::radial()
        };
        assert_eq!(
            GrooveShape::new(&depth, R_I, R_O).unwrap_err().field,
            "grooves.depth_mm"
        );
    }

    #[test]
    fn constraints_report_violations() {
        let s = GrooveShape::new(&Grooves::radial(), R_I, R_O).unwrap();
        let c = s.constraints(&GrooveLimits::default());
        let psi = c.iter().find(|c| c.name == "contact_area_min").unwrap();
        assert_eq!(psi.violation, 0.0);
        let strict = GrooveLimits {
            contact_area_max: 0.5,
            ..GrooveLimits::default()
        };
        let c = s.constraints(&strict);
        let max = c.iter().find(|c| c.name == "contact_area_max").unwrap();
        assert!((max.violation - (max.value - 0.5)).abs() < 1e-15 && max.violation > 0.0);
    }
}
