//! The knee of a front (docs/model.md §7: "the knee, nearest the ideal point in objectives
//! normalised over the front"), for any number of objectives.

use crate::error::OptimError;

/// The index of the member of `front` nearest the ideal point once every objective is mapped
/// onto [0, 1] by the front's own range, (f − min) / (max − min); all objectives minimised.
///
/// Details that fix the answer exactly (they are those of the design crate's two-objective
/// `knee_index`, so both give the same index):
/// - an objective without spread over the front (max = min) is divided by 1 instead, so its
///   normalised value is 0 for every member and it does not decide;
/// - the squared distance is summed over the objectives in order, starting with the first
///   objective's term, each term computed as a product `a · a`;
/// - the smallest squared distance under `f64::total_cmp` wins, and among equal distances the
///   member that comes first in `front`.
///
/// A front of one design is its own knee. An empty front, rows of different lengths, a row
/// without objectives or a non-finite objective are errors.
pub fn knee_index<T: AsRef<[f64]>>(front: &[T]) -> Result<usize, OptimError> {
    let first = front
        .first()
        .ok_or_else(|| OptimError::InvalidData("the knee of an empty front is undefined".into()))?;
    let m = first.as_ref().len();
    if m == 0 {
        return Err(OptimError::InvalidData(
            "the front's designs have no objectives".into(),
        ));
    }
    for (i, row) in front.iter().enumerate() {
        let row = row.as_ref();
        if row.len() != m {
            return Err(OptimError::InvalidData(format!(
                "front member {i} has {} objectives, expected {m}",
                row.len()
            )));
        }
        if let Some(k) = row.iter().position(|v| !v.is_finite()) {
            return Err(OptimError::InvalidData(format!(
                "objective {k} of front member {i} is not finite"
            )));
        }
    }
    let column = |k: usize| front.iter().map(move |row| row.as_ref()[k]);
    let ranges: Vec<(f64, f64)> = (0..m)
        .map(|k| {
            let lo = column(k).fold(f64::INFINITY, f64::min);
            let hi = column(k).fold(f64::NEG_INFINITY, f64::max);
            (lo, if hi > lo { hi - lo } else { 1.0 })
        })
        .collect();
    let distance = |row: &[f64]| {
        row.iter()
            .zip(&ranges)
            .map(|(v, (lo, span))| {
                let a = (v - lo) / span;
                a * a
            })
            .reduce(|sum, term| sum + term)
            .unwrap_or(0.0)
    };
    let distances: Vec<f64> = front.iter().map(|row| distance(row.as_ref())).collect();
    Ok((0..front.len())
        .min_by(|&i, &j| distances[i].total_cmp(&distances[j]))
        .unwrap_or(0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The documented two-objective rule written out directly: per objective the span
    /// max − min (1 when zero), the squared distance a·a + b·b of the normalised point from
    /// the origin, and the first index with the smallest distance by `total_cmp`.
    fn two_objective_rule(front: &[[f64; 2]]) -> usize {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in front {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let span = |k: usize| if hi[k] > lo[k] { hi[k] - lo[k] } else { 1.0 };
        let mut best = 0;
        let mut best_distance = f64::INFINITY;
        for (i, p) in front.iter().enumerate() {
            let a = (p[0] - lo[0]) / span(0);
            let b = (p[1] - lo[1]) / span(1);
            let d = a * a + b * b;
            if i == 0 || d.total_cmp(&best_distance).is_lt() {
                best = i;
                best_distance = d;
            }
        }
        best
    }

    #[test]
    fn hand_computed_knees() {
        // Normalised over the front: (0, 1), (1, 0), (0.5, 0.5); the last is nearest (0, 0).
        let front = [[0.0, 10.0], [4.0, 0.0], [2.0, 5.0]];
        assert_eq!(knee_index(&front), Ok(2));
        // A tie between the two ends goes to the first member.
        assert_eq!(knee_index(&[[0.0, 1.0], [1.0, 0.0]]), Ok(0));
        assert_eq!(knee_index(&[[1.0, 0.0], [0.0, 1.0]]), Ok(0));
        // One design is its own knee; identical designs resolve to the first.
        assert_eq!(knee_index(&[[3.0, 7.0]]), Ok(0));
        assert_eq!(knee_index(&[[3.0, 7.0], [3.0, 7.0]]), Ok(0));
        // A constant objective does not decide (and does not divide by zero): the smallest
        // second objective wins.
        assert_eq!(knee_index(&[[5.0, 3.0], [5.0, 1.0], [5.0, 2.0]]), Ok(1));
        // Three objectives: normalised (0, 1, 1), (1, 0, 0), (0.4, 0.5, 0.2), (0.5, 0.2, 0.4):
        // squared distances 2, 1, 0.45, 0.45; the tie goes to index 2.
        let front3 = vec![
            vec![0.0, 10.0, 5.0],
            vec![10.0, 0.0, 0.0],
            vec![4.0, 5.0, 1.0],
            vec![5.0, 2.0, 2.0],
        ];
        assert_eq!(knee_index(&front3), Ok(2));
    }

    #[test]
    fn bad_fronts_are_errors() {
        let empty: [[f64; 2]; 0] = [];
        assert!(knee_index(&empty).is_err());
        assert!(knee_index(&[vec![1.0, 2.0], vec![1.0]]).is_err());
        assert!(knee_index(&[vec![1.0, f64::NAN]]).is_err());
        assert!(knee_index(&[Vec::<f64>::new()]).is_err());
    }

    #[test]
    fn two_objective_knee_follows_the_documented_rule() {
        let mut rng = Rng::new(12);
        for case in 0..3000 {
            let n = 1 + rng.below(12);
            // Coarse grids make ties and constant columns common; every fourth case is
            // continuous with wide magnitudes.
            let levels = [1, 2, 3, 1000][case % 4];
            let front: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    let v = |rng: &mut Rng| {
                        if levels == 1000 {
                            (rng.next_f64() - 0.3) * 10f64.powi(rng.below(7) as i32 - 3)
                        } else {
                            rng.below(levels) as f64 * 0.1
                        }
                    };
                    [v(&mut rng), v(&mut rng)]
                })
                .collect();
            assert_eq!(
                knee_index(&front),
                Ok(two_objective_rule(&front)),
                "{front:?}"
            );
        }
    }
}
