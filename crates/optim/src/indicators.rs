//! Quality indicators of a front: exact 2-D hypervolume and the inverted generational
//! distance (IGD), both for minimisation (MODEL.md §7: the per-generation history holds the
//! hypervolume; the ZDT tests bound the IGD).

use crate::error::OptimError;
use crate::problem::dominates;

fn check_points(points: &[Vec<f64>], dims: usize, what: &str) -> Result<(), OptimError> {
    for (i, p) in points.iter().enumerate() {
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
    if reference.len() != 2 || reference.iter().any(|r| !r.is_finite()) {
        return Err(OptimError::InvalidData(
            "the hypervolume reference point must have two finite coordinates".into(),
        ));
    }
    check_points(points, 2, "hypervolume")?;
    let mut inside: Vec<[f64; 2]> = points
        .iter()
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
