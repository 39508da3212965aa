//! Non-dominated sorting: the Pareto fronts of a set of objective vectors (minimisation), as
//! Deb et al.'s (2002) fast non-dominated sort defines them, computed by the efficient
//! non-dominated sort with binary search (ENS-BS, Zhang, Tian, Cheng & Jin 2015) instead of
//! Deb's full table of n² dominance relations.
//!
//! The points are visited in lexicographic order, so every point that dominates the current
//! one has already been placed. The current point goes into the first front none of whose
//! members dominates it; "dominated by a member of front k" holds for every front before the
//! point's own and for none after it (dominance is transitive), so that front is found by
//! binary search. With two objectives the members of a front, in the order they were added,
//! have decreasing f2, so only the last one added can be the first to dominate a later
//! point: each test is one comparison, and the sort costs O(n log n).

use std::cmp::Ordering;

use crate::problem::dominates;

/// An objective value as dominance sees it: −0 and +0 are the same value.
fn canonical(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

/// Lexicographic order of objective vectors, with −0 and +0 equal as dominance sees them.
/// NaN (never produced by a checked evaluation) is ordered by `total_cmp`, which keeps the
/// order total so that sorting cannot fail.
pub(crate) fn lexicographic(a: &[f64], b: &[f64]) -> Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| canonical(*x).total_cmp(&canonical(*y)))
        .find(|o| o.is_ne())
        .unwrap_or(Ordering::Equal)
}

/// The rank (front index, 0 for the non-dominated points) of every point.
fn ranks(objectives: &[&[f64]]) -> Vec<usize> {
    if objectives.first().is_some_and(|o| o.len() == 2) {
        return ranks_two_objectives(objectives);
    }
    let mut order: Vec<usize> = (0..objectives.len()).collect();
    // Points that compare equal are equal in every objective and share a rank whatever their
    // order, so the sort need not be stable.
    order.sort_unstable_by(|&a, &b| lexicographic(objectives[a], objectives[b]));
    // ENS-BS with every member of a front tested, newest first (the most likely to dominate).
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    let mut rank = vec![0; objectives.len()];
    for p in order {
        let k = fronts.partition_point(|front| {
            front
                .iter()
                .rev()
                .any(|&q| dominates(objectives[q], objectives[p]))
        });
        if k == fronts.len() {
            fronts.push(Vec::new());
        }
        fronts[k].push(p);
        rank[p] = k;
    }
    rank
}

/// ENS-BS for two objectives, where each front is represented by its newest member; the
/// points are sorted as copied (f1, f2, index) triples rather than through their indices.
fn ranks_two_objectives(objectives: &[&[f64]]) -> Vec<usize> {
    let mut points: Vec<(f64, f64, usize)> = objectives
        .iter()
        .enumerate()
        .map(|(i, o)| (canonical(o[0]), canonical(o[1]), i))
        .collect();
    points.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut newest: Vec<[f64; 2]> = Vec::new();
    let mut rank = vec![0; objectives.len()];
    for (f1, f2, i) in points {
        let k = newest.partition_point(|q| dominates(q, &[f1, f2]));
        if k == newest.len() {
            newest.push([f1, f2]);
        } else {
            newest[k] = [f1, f2];
        }
        rank[i] = k;
    }
    rank
}

/// The Pareto fronts of `objectives` (minimisation) as index lists, best front first and
/// indices ascending inside each front; sorting stops once at least `stop_after` points are
/// ranked, as pymoo's `n_stop_if_ranked` does (the front that reaches the count is complete).
/// Equal points share a front. The objective vectors must have equal lengths and no NaN (as
/// every checked evaluation of this crate); with NaN the fronts are unspecified.
pub fn non_dominated_fronts(objectives: &[&[f64]], stop_after: usize) -> Vec<Vec<usize>> {
    let rank = ranks(objectives);
    let count = rank.iter().max().map_or(0, |r| r + 1);
    let mut sizes = vec![0; count];
    for &r in &rank {
        sizes[r] += 1;
    }
    let mut fronts: Vec<Vec<usize>> = sizes.into_iter().map(Vec::with_capacity).collect();
    for (i, &r) in rank.iter().enumerate() {
        fronts[r].push(i);
    }
    let mut ranked = 0;
    let kept = fronts
        .iter()
        .position(|front| {
            ranked += front.len();
            ranked >= stop_after
        })
        .map_or(count, |last| last + 1);
    fronts.truncate(kept);
    fronts
}
