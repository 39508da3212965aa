//! Bracketed root finding on one variable (the rupture radius of docs/model.md §4).
//!
//! Reference: R. P. Brent, *Algorithms for Minimization without Derivatives* (1973), ch. 4, in
//! the form of Press et al., *Numerical Recipes*, 3rd ed., §9.3 (`zbrent`).

/// Brent's root finder on a bracket [a, b] with f(a) ≤ 0 < f(b) (or any sign change), to an
/// absolute abscissa tolerance `tol`. Returns the bracket end nearest the root if f is not
/// finite somewhere (never loops: at most 200 iterations).
pub fn brent(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    let (mut a, mut b) = (a, b);
    let (mut fa, mut fb) = (f(a), f(b));
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 || fb == 0.0 || !fb.is_finite() {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_roots_to_tolerance() {
        let root = brent(|x| x * x - 2.0, 0.0, 2.0, 1e-12);
        assert!((root - 2f64.sqrt()).abs() < 1e-11);
        let root = brent(|x| (x - 0.3).powi(3), -1.0, 1.0, 1e-12);
        assert!((root - 0.3).abs() < 1e-4);
    }
}
