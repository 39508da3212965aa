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
//! point: each test is one comparison, and the sort costs O(n log n). With three objectives
//! each front keeps the 2-D staircase of its members' (f2, f3) and a test is a binary search
//! in it; with more, every member of the front is tested (O(M n²) when all points share one
//! front, as Deb's sort always costs).

use crate::problem::dominates;
use crate::staircase::Staircase;

/// An integer that orders exactly like `f64::total_cmp` on `v`: sorting by it is sorting by
/// `total_cmp`, with plain integer comparisons.
pub(crate) fn total_order_key(v: f64) -> u64 {
    let bits = v.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    }
}

/// [`total_order_key`] of `v` as dominance sees it: −0 and +0 are one value (NaN, never
/// produced by a checked evaluation, sorts by its bits).
pub(crate) fn order_key(v: f64) -> u64 {
    total_order_key(if v == 0.0 { 0.0 } else { v })
}

/// The points' first `m` objectives as [`order_key`]s, point `i` at `[i * m..(i + 1) * m]`:
/// comparing two such slices is the lexicographic order of the points, with −0 and +0 equal.
/// (A point with fewer objectives, against the callers' contract, gets the key of 0 for the
/// missing ones rather than a panic.)
fn lexicographic_keys(objectives: &[&[f64]], m: usize) -> Vec<u64> {
    objectives
        .iter()
        .flat_map(|o| (0..m).map(|k| order_key(o.get(k).copied().unwrap_or(0.0))))
        .collect()
}

/// The rank (front index, 0 for the non-dominated points) of every point.
fn ranks(objectives: &[&[f64]]) -> Vec<usize> {
    let m = objectives.first().map_or(0, |o| o.len());
    if objectives.iter().all(|o| o.len() == 2) {
        return ranks_two_objectives(objectives);
    }
    if objectives.iter().all(|o| o.len() == 3) {
        return ranks_three_objectives(objectives);
    }
    let keys = lexicographic_keys(objectives, m);
    let key = |i: usize| &keys[i * m..(i + 1) * m];
    let mut order: Vec<usize> = (0..objectives.len()).collect();
    // Points that compare equal are equal in every objective and share a rank whatever their
    // order, so the sort need not be stable.
    order.sort_unstable_by(|&a, &b| key(a).cmp(key(b)));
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
/// points are sorted as (key, key, index) triples rather than through their indices.
fn ranks_two_objectives(objectives: &[&[f64]]) -> Vec<usize> {
    let mut points: Vec<(u64, u64, usize)> = objectives
        .iter()
        .enumerate()
        .map(|(i, o)| (order_key(o[0]), order_key(o[1]), i))
        .collect();
    points.sort_unstable();
    let mut newest: Vec<[f64; 2]> = Vec::new();
    let mut rank = vec![0; objectives.len()];
    for (_, _, p) in points {
        let f = [objectives[p][0], objectives[p][1]];
        let k = newest.partition_point(|q| dominates(q, &f));
        if k == newest.len() {
            newest.push(f);
        } else {
            newest[k] = f;
        }
        rank[p] = k;
    }
    rank
}

/// ENS-BS for three objectives, where each front is represented by the staircase of its
/// members' (f2, f3), tagged with the smallest f1 at each step. A point is visited after every
/// point that is lexicographically smaller, so each member q of a front has q1 ≤ p1, and q
/// dominates p exactly when (q2, q3) ≤ (p2, p3) and q ≠ p. The step with the largest f2 ≤ p2
/// has the smallest f3 of the front's members with f2 ≤ p2: p is dominated if that f3 is
/// below p3, or equal with a smaller f2, or equal in both with a smaller f1. Members whose
/// projection another member's dominates or equals are not needed: that member dominates
/// every point they dominate (or, with an equal projection and f1, is the same point).
fn ranks_three_objectives(objectives: &[&[f64]]) -> Vec<usize> {
    let mut points: Vec<([u64; 3], usize)> = objectives
        .iter()
        .enumerate()
        .map(|(i, o)| ([order_key(o[0]), order_key(o[1]), order_key(o[2])], i))
        .collect();
    points.sort_unstable();
    let mut fronts: Vec<Staircase<f64>> = Vec::new();
    let mut rank = vec![0; objectives.len()];
    for (_, p) in points {
        let f = objectives[p];
        let dominated_by = |front: &Staircase<f64>| {
            front
                .lowest_up_to(f[1])
                .is_some_and(|&(q2, q3, q1)| q3 < f[2] || (q3 == f[2] && (q2 < f[1] || q1 < f[0])))
        };
        let k = fronts.partition_point(dominated_by);
        if k == fronts.len() {
            fronts.push(Staircase::new());
        }
        fronts[k].insert(f[1], f[2], f[0]);
        rank[p] = k;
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
