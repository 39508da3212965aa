//! Derivatives of the contact law of docs/model.md §5.2 (paper Eqs 18–19) with respect to the
//! state, for the variational equations of the period maps of step 3b (docs/model.md §5.3).
//!
//! Both frames of step 3b write the state as y = (z, a, b, ż, ȧ, ḃ) with the tilt (a, b) (the
//! stationary (α, β) or the turning-frame (u, v), which have the same modulus and rim
//! geometry), so one gradient serves both. The law `F = max(0, k_s·δ + c_s·δ̇)` where δ > 0 is
//! differentiated on the side of its kinks that the state lies on (zero where the force is
//! zero), as the right-hand side itself evaluates it; below a tilt of 1e-12 rad the rim
//! direction is undefined and, as in the right-hand sides, the rim rate and the moment are 0.

/// Tilt magnitude below which a contact force has no moment (docs/model.md §5.2).
const TILT_EPS: f64 = 1e-12;

/// The rim contact parameters (docs/model.md §5.2).
#[derive(Debug, Clone, Copy)]
pub(super) struct Rim {
    pub(super) r_o: f64,
    pub(super) h_upper: f64,
    pub(super) h_lower: f64,
    pub(super) k_s: f64,
    pub(super) c_s: f64,
}

/// Gradients in y of the axial contact force F_c,l − F_c,u and of the two tilt components of
/// the contact moment (a, b)·r_o·(F_c,u + F_c,l)/|tilt| (docs/model.md §5.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ContactGradient {
    pub(super) axial: [f64; 6],
    pub(super) moment: [[f64; 6]; 2],
}

impl Rim {
    /// The gradients of the contact forces at y (module docs).
    pub(super) fn gradient(&self, y: &[f64; 6]) -> ContactGradient {
        let [z, a, b, zd, ad, bd] = *y;
        let tilt = (a * a + b * b).sqrt();
        let r = self.r_o;
        // ∂|tilt|/∂y, the rim rate w = r_o(aȧ + bḃ)/|tilt| and ∂w/∂y.
        let (e, w, dw) = if tilt >= TILT_EPS {
            let (ea, eb) = (a / tilt, b / tilt);
            let t3 = tilt * tilt * tilt;
            let cross = ad * b - bd * a;
            (
                [0.0, ea, eb, 0.0, 0.0, 0.0],
                r * (a * ad + b * bd) / tilt,
                [
                    0.0,
                    r * b * cross / t3,
                    -r * a * cross / t3,
                    0.0,
                    r * ea,
                    r * eb,
                ],
            )
        } else {
            ([0.0; 6], 0.0, [0.0; 6])
        };
        let rim = r * tilt;
        // (force, gradient) of one side with approach δ = ±z + r_o|tilt| − h and rate ±ż + w.
        let side = |sign: f64, h: f64| -> (f64, [f64; 6]) {
            let delta = sign * z + rim - h;
            let force = self.k_s * delta + self.c_s * (sign * zd + w);
            if delta > 0.0 && force > 0.0 {
                let mut g: [f64; 6] =
                    std::array::from_fn(|k| self.k_s * r * e[k] + self.c_s * dw[k]);
                g[0] += self.k_s * sign;
                g[3] += self.c_s * sign;
                (force, g)
            } else {
                (0.0, [0.0; 6])
            }
        };
        let (fu, gu) = side(1.0, self.h_upper);
        let (fl, gl) = side(-1.0, self.h_lower);
        let axial = std::array::from_fn(|k| gl[k] - gu[k]);
        let mut moment = [[0.0; 6]; 2];
        if tilt >= TILT_EPS {
            // m = (a, b)·g with g = r_o·S/|tilt|, S = F_c,u + F_c,l.
            let s = fu + fl;
            let g = r * s / tilt;
            let dg: [f64; 6] =
                std::array::from_fn(|k| r * ((gu[k] + gl[k]) / tilt - s * e[k] / tilt / tilt));
            for (c, (row, q)) in moment.iter_mut().zip([a, b]).enumerate() {
                for k in 0..6 {
                    row[k] = q * dg[k];
                }
                row[1 + c] += g;
            }
        }
        ContactGradient { axial, moment }
    }
}
