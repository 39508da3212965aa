//! Eigenvalues of small dense real matrices (no allocation): the stability analysis of
//! docs/model.md §5.3 step 2 and of the steady whirl of step 3a.
//!
//! Reference: Parlett & Reinsch, "Balancing a matrix for calculation of eigenvalues and
//! eigenvectors", Numer. Math. 13 (1969); EISPACK `balanc`/`elmhes`/`hqr`; Press et al.,
//! *Numerical Recipes*, 3rd ed., §11.5–11.6. nalgebra's Schur decomposition is not used: on the
//! undamped gyroscopic matrix (purely imaginary spectrum) it fails to converge.

use nalgebra::Complex;

/// Eigenvalues of a small dense real matrix (no allocation): balancing by powers of 2
/// (Parlett–Reinsch), reduction to upper Hessenberg form by stabilised elementary similarity
/// transforms, and the Francis implicit double-shift QR iteration with exceptional shifts after
/// 10 and 20 iterations (EISPACK `balanc`/`elmhes`/`hqr`, as in Numerical Recipes §11.5–11.6).
/// `None` when an eigenvalue needs more than 30 iterations or the input is not finite.
pub fn real_eigenvalues<const N: usize>(mut a: [[f64; N]; N]) -> Option<[Complex<f64>; N]> {
    if N == 0 || a.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    balance(&mut a);
    hessenberg(&mut a);
    hessenberg_qr(a)
}

/// Parlett–Reinsch balancing by exact powers of 2 (a similarity: eigenvalues unchanged).
fn balance<const N: usize>(a: &mut [[f64; N]; N]) {
    const RADIX: f64 = 2.0;
    // Balancing converges in a few sweeps; the cap only guards against non-termination.
    for _ in 0..100 {
        let mut done = true;
        for i in 0..N {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..N).filter(|&j| j != i) {
                c += a[j][i].abs();
                r += a[i][j].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for v in a[i].iter_mut() {
                    *v /= f;
                }
                for row in a.iter_mut() {
                    row[i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Reduction to upper Hessenberg form by Gaussian elimination with pivoting (EISPACK
/// `elmhes`); entries below the subdiagonal are set to zero.
fn hessenberg<const N: usize>(a: &mut [[f64; N]; N]) {
    for m in 1..N.saturating_sub(1) {
        let mut x: f64 = 0.0;
        let mut piv = m;
        for (j, row) in a.iter().enumerate().skip(m) {
            if row[m - 1].abs() > x.abs() {
                x = row[m - 1];
                piv = j;
            }
        }
        if piv != m {
            a.swap(piv, m);
            for row in a.iter_mut() {
                row.swap(piv, m);
            }
        }
        if x != 0.0 {
            for i in m + 1..N {
                let y = a[i][m - 1] / x;
                if y != 0.0 {
                    a[i][m - 1] = 0.0;
                    let pivot = a[m];
                    for (v, pv) in a[i].iter_mut().zip(pivot).skip(m) {
                        *v -= y * pv;
                    }
                    for row in a.iter_mut() {
                        row[m] += y * row[i];
                    }
                }
            }
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix (EISPACK `hqr`), eigenvalues only.
// Index arithmetic over several rows at once, kept as in the published algorithm.
#[allow(clippy::many_single_char_names, clippy::needless_range_loop)]
fn hessenberg_qr<const N: usize>(mut a: [[f64; N]; N]) -> Option<[Complex<f64>; N]> {
    let mut wr = [0.0; N];
    let mut wi = [0.0; N];
    let mut anorm = 0.0;
    for (i, row) in a.iter().enumerate() {
        for v in &row[i.saturating_sub(1)..] {
            anorm += v.abs();
        }
    }
    let sign = |a: f64, b: f64| if b >= 0.0 { a.abs() } else { -a.abs() };
    let mut nn = N as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let nu = nn as usize;
            // Look for a single small subdiagonal element.
            let mut l = nu;
            while l >= 1 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[nu][nu];
            if l == nu {
                // One root found.
                wr[nu] = x + t;
                wi[nu] = 0.0;
                nn -= 1;
            } else {
                let mut y = a[nu - 1][nu - 1];
                let mut w = a[nu][nu - 1] * a[nu - 1][nu];
                if l == nu - 1 {
                    // Two roots found.
                    let p = 0.5 * (y - x);
                    let q = p * p + w;
                    let z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        let z = p + sign(z, p);
                        wr[nu - 1] = x + z;
                        wr[nu] = if z != 0.0 { x - w / z } else { x + z };
                        wi[nu - 1] = 0.0;
                        wi[nu] = 0.0;
                    } else {
                        wr[nu - 1] = x + p;
                        wr[nu] = x + p;
                        wi[nu - 1] = -z;
                        wi[nu] = z;
                    }
                    nn -= 2;
                } else {
                    if its == 30 {
                        return None;
                    }
                    if its == 10 || its == 20 {
                        // Exceptional shift.
                        t += x;
                        for (i, row) in a.iter_mut().enumerate().take(nu + 1) {
                            row[i] -= x;
                        }
                        let s = a[nu][nu - 1].abs() + a[nu - 1][nu - 2].abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    // Form the shift and look for two consecutive small subdiagonal elements.
                    let mut m = nu - 2;
                    let (mut p, mut q, mut r);
                    loop {
                        let z = a[m][m];
                        let rr = x - z;
                        let ss = y - z;
                        p = (rr * ss - w) / a[m + 1][m] + a[m][m + 1];
                        q = a[m + 1][m + 1] - z - rr - ss;
                        r = a[m + 2][m + 1];
                        let s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in m + 2..=nu {
                        a[i][i - 2] = 0.0;
                        if i != m + 2 {
                            a[i][i - 3] = 0.0;
                        }
                    }
                    // Double QR step on rows l..nn and columns m..nn.
                    for k in m..nu {
                        if k != m {
                            p = a[k][k - 1];
                            q = a[k + 1][k - 1];
                            r = if k != nu - 1 { a[k + 2][k - 1] } else { 0.0 };
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        let s = sign((p * p + q * q + r * r).sqrt(), p);
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a[k][k - 1] = -a[k][k - 1];
                                }
                            } else {
                                a[k][k - 1] = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            let z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nu {
                                let mut pp = a[k][j] + q * a[k + 1][j];
                                if k != nu - 1 {
                                    pp += r * a[k + 2][j];
                                    a[k + 2][j] -= pp * z;
                                }
                                a[k + 1][j] -= pp * y;
                                a[k][j] -= pp * x;
                            }
                            let mmin = nu.min(k + 3);
                            for row in a.iter_mut().take(mmin + 1).skip(l) {
                                let mut pp = x * row[k] + y * row[k + 1];
                                if k != nu - 1 {
                                    pp += z * row[k + 2];
                                    row[k + 2] -= pp * r;
                                }
                                row[k + 1] -= pp * q;
                                row[k] -= pp;
                            }
                        }
                    }
                }
            }
            if nn < 0 || l as isize >= nn - 1 {
                break;
            }
        }
    }
    Some(std::array::from_fn(|i| Complex::new(wr[i], wi[i])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalue_solver_matches_known_spectra() {
        // Companion matrix of (x − 1)(x + 2)(x − 0.5)(x² + 4)(x² + 2x + 5): roots
        // 1, −2, 0.5, ±2i, −1 ± 2i; the coefficients come from multiplying the factors out below.
        let factors: [&[f64]; 5] = [
            &[-1.0, 1.0],
            &[2.0, 1.0],
            &[-0.5, 1.0],
            &[4.0, 0.0, 1.0],
            &[5.0, 2.0, 1.0],
        ];
        let mut poly = vec![1.0];
        for f in factors {
            let mut next = vec![0.0; poly.len() + f.len() - 1];
            for (i, a) in poly.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    next[i + j] += a * b;
                }
            }
            poly = next;
        }
        // poly[k] is the coefficient of x^k, monic of degree 7.
        let mut a = [[0.0; 7]; 7];
        for (j, c) in poly.iter().take(7).enumerate() {
            a[0][6 - j] = -c;
        }
        for i in 1..7 {
            a[i][i - 1] = 1.0;
        }
        let ev = real_eigenvalues(a).expect("converges");
        let want = [
            Complex::new(1.0, 0.0),
            Complex::new(-2.0, 0.0),
            Complex::new(0.5, 0.0),
            Complex::new(0.0, 2.0),
            Complex::new(0.0, -2.0),
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
        ];
        for w in want {
            assert!(
                ev.iter().any(|e| (e - w).norm() < 1e-9),
                "{w} not in {ev:?}"
            );
        }
        // A rotation generator (purely imaginary pair) and a defective-free triangular case.
        let ev = real_eigenvalues([[0.0, -3.0], [3.0, 0.0]]).expect("converges");
        assert!(ev
            .iter()
            .all(|e| e.re.abs() < 1e-15 && (e.im.abs() - 3.0).abs() < 1e-14));
        let ev = real_eigenvalues([[2.0, 1.0, 4.0], [0.0, -1.0, 7.0], [0.0, 0.0, 5.0]])
            .expect("converges");
        for w in [2.0, -1.0, 5.0] {
            assert!(ev.iter().any(|e| (e - Complex::new(w, 0.0)).norm() < 1e-14));
        }
        assert!(real_eigenvalues([[f64::NAN]]).is_none());
    }
}
