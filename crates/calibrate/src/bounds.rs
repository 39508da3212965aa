//! Bounds by a smooth change of variables, so that an unconstrained Levenberg–Marquardt never
//! leaves them: x = l + (u_b − l)·(1 + sin u)/2 for an unbounded internal variable u
//! (the transformation of MINUIT, F. James and M. Roos, Comput. Phys. Commun. 10 (1975) 343).
//!
//! The map is smooth and periodic, so a step of any size lands inside the bounds, and near the
//! middle of the interval it is nearly linear. Its derivative vanishes on the bounds
//! themselves, where the fit could not move a parameter: starts are therefore kept a little
//! inside ([`BoxMap::interior`]). Standard errors are computed in x, not in u (see
//! `uncertainty`), so the map does not distort them.

/// The sine map onto [lower, upper].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BoxMap {
    lower: f64,
    upper: f64,
}

/// Starts are moved at least this fraction of the range away from the bounds.
const INTERIOR_FRACTION: f64 = 1e-3;

impl BoxMap {
    pub fn new(lower: f64, upper: f64) -> Self {
        Self { lower, upper }
    }

    /// x(u), clamped against rounding.
    pub fn to_bounded(self, u: f64) -> f64 {
        let x = self.lower + (self.upper - self.lower) * 0.5 * (1.0 + u.sin());
        x.clamp(self.lower, self.upper)
    }

    /// The u in [−π/2, π/2] with x(u) = x.
    pub fn to_unbounded(self, x: f64) -> f64 {
        (2.0 * (x - self.lower) / (self.upper - self.lower) - 1.0)
            .clamp(-1.0, 1.0)
            .asin()
    }

    /// dx/du.
    pub fn derivative(self, u: f64) -> f64 {
        (self.upper - self.lower) * 0.5 * u.cos()
    }

    /// `x` moved inside the bounds by at least 0.1 % of the range.
    pub fn interior(self, x: f64) -> f64 {
        let margin = INTERIOR_FRACTION * (self.upper - self.lower);
        x.clamp(self.lower + margin, self.upper - margin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_stays_in_bounds_inverts_and_has_the_right_derivative() {
        let map = BoxMap::new(0.01, 0.5);
        for k in -40..=40 {
            let u = 0.37 * f64::from(k);
            let x = map.to_bounded(u);
            assert!((0.01..=0.5).contains(&x));
            let h = 1e-6;
            let numeric = (map.to_bounded(u + h) - map.to_bounded(u - h)) / (2.0 * h);
            assert!((numeric - map.derivative(u)).abs() < 1e-8, "u = {u}");
        }
        for x in [0.01, 0.1, 0.255, 0.49, 0.5] {
            let back = map.to_bounded(map.to_unbounded(x));
            assert!((back - x).abs() < 1e-15, "{x} -> {back}");
        }
        assert_eq!(map.interior(0.01), 0.01 + 1e-3 * 0.49);
        assert_eq!(map.interior(0.3), 0.3);
    }
}
