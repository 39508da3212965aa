//! Quality indicators of a front: exact 2-D and 3-D hypervolume and the inverted generational
//! distance (IGD), all for minimisation (docs/model.md §7: the per-generation history holds the
//! hypervolume; the ZDT and DTLZ2 tests bound the IGD).

use crate::error::OptimError;
use crate::problem::dominates;
use crate::staircase::Staircase;

fn check_points<T: AsRef<[f64]>>(points: &[T], dims: usize, what: &str) -> Result<(), OptimError> {
    for (i, p) in points.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dims {
            return Err(OptimError::InvalidData(format!(
                "{what} point {i} has {} coordinates, expected {dims}",
                p.len()
            )));
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(OptimError::InvalidData(format!(
                "{what} point {i} is not finite"
            )));
        }
    }
    Ok(())
}

/// Exact hypervolume of a set of 2-D points (minimisation) with respect to `reference`: the
/// area dominated by the set and bounded by the reference point. Points that do not strictly
/// dominate the reference in both objectives contribute nothing. An empty set has volume 0.
pub fn hypervolume_2d(points: &[Vec<f64>], reference: &[f64]) -> Result<f64, OptimError> {
    exact_2d(points, reference)
}

fn exact_2d<T: AsRef<[f64]>>(points: &[T], reference: &[f64]) -> Result<f64, OptimError> {
    if reference.len() != 2 || reference.iter().any(|r| !r.is_finite()) {
        return Err(OptimError::InvalidData(
            "the hypervolume reference point must have two finite coordinates".into(),
        ));
    }
    check_points(points, 2, "hypervolume")?;
    let mut inside: Vec<[f64; 2]> = points
        .iter()
        .map(|p| p.as_ref())
        .filter(|p| p[0] < reference[0] && p[1] < reference[1])
        .map(|p| [p[0], p[1]])
        .collect();
    inside.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    // Sweep in increasing f1: each point that lowers the running minimum of f2 adds the strip
    // between its f2 and the previous minimum, from its f1 to the reference.
    let mut volume = 0.0;
    let mut best_f2 = reference[1];
    for p in inside {
        if p[1] < best_f2 {
            volume += (reference[0] - p[0]) * (best_f2 - p[1]);
            best_f2 = p[1];
        }
    }
    Ok(volume)
}

/// Exact hypervolume of a set of 3-D points (minimisation) with respect to `reference`: the
/// volume dominated by the set and bounded by the reference point. As in [`hypervolume_2d`],
/// points that do not strictly dominate the reference in every objective contribute nothing,
/// and an empty set has volume 0.
///
/// Slicing along the third objective: between consecutive f3 values of the sorted points the
/// dominated region is a prism whose cross-section is the 2-D region dominated by the points
/// seen so far. That region is kept as a staircase of mutually non-dominated (f1, f2) points,
/// updated per point and measured per slice, O(n²) for n points.
pub fn hypervolume_3d(points: &[Vec<f64>], reference: &[f64]) -> Result<f64, OptimError> {
    exact_3d(points, reference)
}

fn exact_3d<T: AsRef<[f64]>>(points: &[T], reference: &[f64]) -> Result<f64, OptimError> {
    if reference.len() != 3 || reference.iter().any(|r| !r.is_finite()) {
        return Err(OptimError::InvalidData(
            "the hypervolume reference point must have three finite coordinates".into(),
        ));
    }
    check_points(points, 3, "hypervolume")?;
    let mut inside: Vec<[f64; 3]> = points
        .iter()
        .map(|p| p.as_ref())
        .filter(|p| p.iter().zip(reference).all(|(v, r)| v < r))
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    inside.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut staircase = Staircase::new();
    let mut volume = 0.0;
    for (i, p) in inside.iter().enumerate() {
        staircase.insert(p[0], p[1], ());
        let next_f3 = inside.get(i + 1).map_or(reference[2], |q| q[2]);
        if next_f3 > p[2] {
            volume += staircase.area(reference[0], reference[1]) * (next_f3 - p[2]);
        }
    }
    Ok(volume)
}

/// Exact hypervolume for two or three objectives ([`hypervolume_2d`], [`hypervolume_3d`]),
/// chosen by the dimension of `reference`.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> Result<f64, OptimError> {
    hypervolume_of(points, reference)
}

/// [`hypervolume`] of points given as any slices (NSGA-II's history passes borrowed rows).
pub(crate) fn hypervolume_of<T: AsRef<[f64]>>(
    points: &[T],
    reference: &[f64],
) -> Result<f64, OptimError> {
    match reference.len() {
        2 => exact_2d(points, reference),
        3 => exact_3d(points, reference),
        n => Err(OptimError::InvalidData(format!(
            "the exact hypervolume is available for two or three objectives, the reference \
             point has {n} coordinates"
        ))),
    }
}

/// Inverted generational distance: the mean, over the points of `reference_front`, of the
/// Euclidean distance to the nearest point of `approximation` (Coello & Reyes Sierra 2004, as
/// pymoo's `IGD`).
pub fn igd(approximation: &[Vec<f64>], reference_front: &[Vec<f64>]) -> Result<f64, OptimError> {
    if approximation.is_empty() || reference_front.is_empty() {
        return Err(OptimError::InvalidData(
            "IGD needs two non-empty point sets".into(),
        ));
    }
    let dims = reference_front[0].len();
    check_points(reference_front, dims, "reference front")?;
    check_points(approximation, dims, "approximation")?;
    let total: f64 = reference_front
        .iter()
        .map(|r| {
            approximation
                .iter()
                .map(|a| a.iter().zip(r).map(|(x, y)| (x - y) * (x - y)).sum::<f64>())
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    Ok(total / reference_front.len() as f64)
}

/// The points of `points` that no other point dominates (first occurrence of duplicates kept).
pub fn non_dominated(points: &[Vec<f64>]) -> Vec<Vec<f64>> {
    points
        .iter()
        .enumerate()
        .filter(|(i, p)| {
            !points
                .iter()
                .enumerate()
                .any(|(j, q)| dominates(q, p) || (j < *i && q == *p))
        })
        .map(|(_, p)| p.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The union volume of the boxes [p, reference] of `points` by inclusion–exclusion: the
    /// intersection of the boxes of a subset is the box from their componentwise maximum, and
    /// subsets of odd size add, of even size subtract. Exponential; for a dozen points at most.
    fn inclusion_exclusion(points: &[Vec<f64>], reference: &[f64]) -> f64 {
        let n = points.len();
        let mut volume = 0.0;
        for subset in 1u32..(1 << n) {
            let corner: Vec<f64> = (0..reference.len())
                .map(|k| {
                    (0..n)
                        .filter(|i| subset & (1 << i) != 0)
                        .map(|i| points[i][k])
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect();
            let size: f64 = corner
                .iter()
                .zip(reference)
                .map(|(c, r)| (r - c).max(0.0))
                .product();
            if subset.count_ones() % 2 == 1 {
                volume += size;
            } else {
                volume -= size;
            }
        }
        volume
    }

    #[test]
    fn hypervolume_3d_of_hand_computed_boxes() {
        let r = [4.0, 4.0, 4.0];
        // Boxes up to (4, 4, 4): A from (1, 2, 3) is 3·2·1 = 6, B from (2, 1, 2) is 2·3·2 = 12,
        // C from (3, 3, 1) is 1·1·3 = 3. Pairwise intersections start at the componentwise
        // maxima: A∩B at (2, 2, 3): 2·2·1 = 4; A∩C at (3, 3, 3): 1; B∩C at (3, 3, 2): 1·1·2 = 2;
        // A∩B∩C at (3, 3, 3): 1. Union: 6 + 12 + 3 − 4 − 1 − 2 + 1 = 15.
        let boxes = vec![
            vec![1.0, 2.0, 3.0],
            vec![2.0, 1.0, 2.0],
            vec![3.0, 3.0, 1.0],
        ];
        assert_eq!(hypervolume_3d(&boxes, &r), Ok(15.0));
        assert_eq!(inclusion_exclusion(&boxes, &r), 15.0);
        assert_eq!(hypervolume(&boxes, &r), Ok(15.0));
        // One point: its box alone, 3 · 2 · 1.
        assert_eq!(hypervolume_3d(&[vec![1.0, 2.0, 3.0]], &r), Ok(6.0));
    }

    #[test]
    fn hypervolume_3d_ignores_what_adds_no_volume() {
        let r = [4.0, 4.0, 4.0];
        let boxes = vec![
            vec![1.0, 2.0, 3.0],
            vec![2.0, 1.0, 2.0],
            vec![3.0, 3.0, 1.0],
        ];
        let mut noisy = boxes.clone();
        noisy.extend([
            // A duplicate, a point dominated by B, a point weakly dominated by C (equal f1, f2).
            vec![2.0, 1.0, 2.0],
            vec![3.0, 2.0, 3.5],
            vec![3.0, 3.0, 2.0],
            // Outside the reference box, and on its boundary (zero volume).
            vec![0.5, 0.5, 5.0],
            vec![-1.0, 4.0, 0.0],
            vec![0.0, 0.0, 4.0],
        ]);
        assert_eq!(hypervolume_3d(&noisy, &r), Ok(15.0));
        assert_eq!(hypervolume_3d(&[], &r), Ok(0.0));
        assert_eq!(hypervolume_3d(&[vec![5.0, 5.0, 5.0]], &r), Ok(0.0));
        // Points sharing f3 (slices of zero thickness) and sharing f1 within one slice.
        let flat = vec![
            vec![1.0, 3.0, 0.0],
            vec![1.0, 2.0, 0.0],
            vec![2.0, 1.0, 0.0],
        ];
        let flat_2d: Vec<Vec<f64>> = flat.iter().map(|p| p[..2].to_vec()).collect();
        // With f3 = 0 everywhere and the reference's f3 = 1 the volume is the 2-D area.
        assert_eq!(
            hypervolume_3d(&flat, &[4.0, 4.0, 1.0]),
            hypervolume_2d(&flat_2d, &[4.0, 4.0])
        );
        assert!(hypervolume_3d(&boxes, &[4.0, 4.0]).is_err());
        assert!(hypervolume_3d(&boxes, &[4.0, 4.0, f64::NAN]).is_err());
        assert!(hypervolume_3d(&[vec![1.0, 2.0]], &r).is_err());
        assert!(hypervolume_3d(&[vec![1.0, 2.0, f64::INFINITY]], &r).is_err());
    }

    #[test]
    fn hypervolume_3d_of_the_dtlz2_reference_front_matches_pymoo() {
        // pymoo 0.6.2: HV(ref_point=[1.1] * 3) of get_problem("dtlz2", n_obj=3).pareto_front
        // on the 91 Das–Dennis directions of 12 partitions.
        let front = crate::testproblems::Dtlz2::new(3, 12).pareto_front(12);
        let hv = hypervolume(&front, &[1.1; 3]).expect("valid front");
        assert!((hv - 0.7448508991884837).abs() < 1e-12, "{hv}");
    }

    #[test]
    fn hypervolume_dispatches_on_the_dimension() {
        let stairs = vec![vec![1.0, 3.0], vec![2.0, 2.0], vec![3.0, 1.0]];
        assert_eq!(hypervolume(&stairs, &[4.0, 4.0]), Ok(6.0));
        assert!(matches!(
            hypervolume(&[vec![1.0; 4]], &[2.0; 4]),
            Err(OptimError::InvalidData(m)) if m.contains("two or three objectives")
        ));
        assert!(hypervolume(&[vec![1.0]], &[2.0]).is_err());
    }

    #[test]
    fn hypervolume_3d_is_exact_on_random_sets() {
        let mut rng = Rng::new(21);
        for _ in 0..200 {
            // Integer coordinates in 0..8 with reference 8: the dominated region is a union of
            // unit cells, counted one by one; and inclusion–exclusion for up to 9 points.
            let n = 1 + rng.below(9);
            let points: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..3).map(|_| rng.below(8) as f64).collect())
                .collect();
            let mut cells = 0;
            for i in 0..8 {
                for j in 0..8 {
                    for k in 0..8 {
                        let cell = [i as f64, j as f64, k as f64];
                        if points
                            .iter()
                            .any(|p| p.iter().zip(&cell).all(|(a, c)| a <= c))
                        {
                            cells += 1;
                        }
                    }
                }
            }
            let r = [8.0; 3];
            let hv = hypervolume_3d(&points, &r).expect("valid points");
            assert_eq!(hv, cells as f64, "{points:?}");
            assert_eq!(inclusion_exclusion(&points, &r), hv, "{points:?}");
            // Continuous coordinates: inclusion–exclusion up to rounding.
            let points: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..3).map(|_| rng.next_f64()).collect())
                .collect();
            let r = [1.0; 3];
            let hv = hypervolume_3d(&points, &r).expect("valid points");
            assert!(
                (hv - inclusion_exclusion(&points, &r)).abs() < 1e-12,
                "{points:?}"
            );
        }
    }

    #[test]
    fn hypervolume_3d_agrees_with_monte_carlo() {
        let mut rng = Rng::new(4);
        let samples = 2_000_000;
        for front_size in [10, 60, 150] {
            // Points near the positive octant of the unit sphere (a DTLZ2-like front), pushed
            // outwards by up to 20 % so that many of them are dominated.
            let points: Vec<Vec<f64>> = (0..front_size)
                .map(|_| {
                    let d: Vec<f64> = (0..3).map(|_| rng.next_f64() + 1e-3).collect();
                    let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                    let radius = 1.0 + 0.2 * rng.next_f64();
                    d.iter().map(|v| radius * v / norm).collect()
                })
                .collect();
            let r = [1.1; 3];
            let box_volume = 1.1f64.powi(3);
            let exact = hypervolume_3d(&points, &r).expect("valid points");
            let hits = (0..samples)
                .filter(|_| {
                    let s = [
                        1.1 * rng.next_f64(),
                        1.1 * rng.next_f64(),
                        1.1 * rng.next_f64(),
                    ];
                    points.iter().any(|p| p.iter().zip(&s).all(|(a, b)| a <= b))
                })
                .count();
            let p = hits as f64 / samples as f64;
            let estimate = p * box_volume;
            // Binomial standard error of the estimate; 4 of them allowed (a chance of 6e-5 of
            // failing by sampling alone, and the seed is fixed), about 2e-3 in absolute terms.
            let sigma = box_volume * (p * (1.0 - p) / samples as f64).sqrt();
            eprintln!(
                "{front_size} points: exact {exact:.6}, Monte Carlo {estimate:.6} ± {sigma:.6}"
            );
            assert!(sigma < 5e-4, "{sigma}");
            assert!(
                (exact - estimate).abs() < 4.0 * sigma,
                "{exact} vs {estimate}"
            );
        }
    }

    #[test]
    fn hypervolume_of_hand_computed_fronts() {
        let r = [4.0, 4.0];
        // One point: a 3 × 2 rectangle.
        assert_eq!(hypervolume_2d(&[vec![1.0, 2.0]], &r), Ok(6.0));
        // Staircase (1,3), (2,2), (3,1): 3·1 + 2·1 + 1·1 counted from the reference = 6.
        let stairs = vec![vec![1.0, 3.0], vec![2.0, 2.0], vec![3.0, 1.0]];
        assert_eq!(hypervolume_2d(&stairs, &r), Ok(6.0));
        // A dominated point, a duplicate and a point beyond the reference change nothing.
        let mut noisy = stairs.clone();
        noisy.extend([vec![2.5, 2.5], vec![2.0, 2.0], vec![0.5, 5.0]]);
        assert_eq!(hypervolume_2d(&noisy, &r), Ok(6.0));
        assert_eq!(hypervolume_2d(&[], &r), Ok(0.0));
        assert!(hypervolume_2d(&stairs, &[4.0]).is_err());
    }

    #[test]
    fn igd_of_the_front_itself_is_zero() {
        let front: Vec<Vec<f64>> = (0..=10)
            .map(|i| vec![i as f64 / 10.0, 1.0 - (i as f64 / 10.0).sqrt()])
            .collect();
        assert_eq!(igd(&front, &front), Ok(0.0));
        // Shifting a front by (0.3, 0.4) moves each image 0.5 away, so IGD ≤ 0.5.
        let shifted: Vec<Vec<f64>> = front.iter().map(|p| vec![p[0] + 0.3, p[1] + 0.4]).collect();
        let d = igd(&shifted, &front).expect("valid sets");
        assert!(d > 0.0 && d <= 0.5 + 1e-12);
        // A single point at the origin: mean distance from (0,0) and (1,0) is 0.5.
        assert_eq!(
            igd(&[vec![0.0, 0.0]], &[vec![0.0, 0.0], vec![1.0, 0.0]]),
            Ok(0.5)
        );
        assert!(igd(&[], &front).is_err());
    }

    #[test]
    fn non_dominated_filter() {
        let pts = vec![
            vec![1.0, 3.0],
            vec![2.0, 2.0],
            vec![2.0, 2.0],
            vec![3.0, 3.0],
        ];
        assert_eq!(non_dominated(&pts), vec![vec![1.0, 3.0], vec![2.0, 2.0]]);
    }
}
