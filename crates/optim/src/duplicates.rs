//! pymoo's duplicate elimination (`DefaultDuplicateElimination`, docs/model.md §7): a design is a
//! duplicate of another if their Euclidean distance in the raw design space is at most 1e-16.
//!
//! [`DesignSet`] answers "is this design a duplicate of any design in the set?" without
//! comparing against every member: the members are kept sorted by one coordinate, and only
//! those whose difference in that coordinate alone could pass the test are compared in full.
//! The answer is exactly that of testing every member with [`is_duplicate`], because the
//! squared distance is a sum of non-negative terms: each term, rounded, is at most the
//! rounded sum, so a member whose one-coordinate term exceeds the threshold cannot be a
//! duplicate.

use crate::problem::Variable;

/// Squared distance threshold: (1e-16)², as pymoo's `epsilon=1e-16` on the distance.
const SQUARED_THRESHOLD: f64 = 1e-32;

/// pymoo's duplicate test: the Euclidean distance of `a` and `b` is at most 1e-16. The squared
/// terms are summed in coordinate order; the partial sums never decrease, so the loop may stop
/// as soon as one exceeds the threshold without changing the answer.
pub(crate) fn is_duplicate(a: &[f64], b: &[f64]) -> bool {
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b) {
        sum += (x - y) * (x - y);
        if sum > SQUARED_THRESHOLD {
            return false;
        }
    }
    sum <= SQUARED_THRESHOLD
}

/// The one-coordinate term of [`is_duplicate`]'s sum: if it exceeds the threshold, so does
/// the whole sum.
fn may_be_duplicate(a: f64, b: f64) -> bool {
    (a - b) * (a - b) <= SQUARED_THRESHOLD
}

/// A growing set of designs of equal length with a fast duplicate query.
pub(crate) struct DesignSet {
    /// The coordinate the members are sorted by: the first continuous variable, whose values
    /// rarely coincide (an integer coordinate would put many members in one run of equal keys).
    key: usize,
    dimensions: usize,
    /// Member `i` is `coordinates[i * dimensions..(i + 1) * dimensions]`.
    coordinates: Vec<f64>,
    /// (key coordinate, member) in non-decreasing order of the key.
    sorted: Vec<(f64, usize)>,
}

impl DesignSet {
    /// An empty set for designs of `vars`, with room for `capacity` of them.
    pub(crate) fn new(vars: &[Variable], capacity: usize) -> Self {
        Self {
            key: vars.iter().position(|v| !v.integer).unwrap_or(0),
            dimensions: vars.len(),
            coordinates: Vec::with_capacity(capacity * vars.len()),
            sorted: Vec::with_capacity(capacity),
        }
    }

    /// Adds every design of `designs` at once (whether or not they duplicate one another),
    /// sorting once instead of inserting each in order.
    pub(crate) fn extend<'a>(&mut self, designs: impl IntoIterator<Item = &'a [f64]>) {
        for x in designs {
            self.sorted.push((x[self.key], self.sorted.len()));
            self.coordinates.extend_from_slice(x);
        }
        self.sorted.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    }

    fn member(&self, i: usize) -> &[f64] {
        &self.coordinates[i * self.dimensions..(i + 1) * self.dimensions]
    }

    /// Whether `x` is a duplicate of some member, exactly as `any(is_duplicate(m, x))` over
    /// the members. The members whose key passes [`may_be_duplicate`] form one contiguous run
    /// around `x`'s place in the order (the term grows with the distance of the keys, and
    /// rounding preserves that order), so the scan stops at the first key on each side that
    /// fails it.
    pub(crate) fn contains(&self, x: &[f64]) -> bool {
        let k = x[self.key];
        let start = self.sorted.partition_point(|&(v, _)| v < k);
        let right = self.sorted[start..]
            .iter()
            .take_while(|&&(v, _)| may_be_duplicate(v, k));
        let left = self.sorted[..start]
            .iter()
            .rev()
            .take_while(|&&(v, _)| may_be_duplicate(v, k));
        right
            .chain(left)
            .any(|&(_, i)| is_duplicate(self.member(i), x))
    }

    /// Adds `x` to the set (whether or not it duplicates a member).
    pub(crate) fn insert(&mut self, x: &[f64]) {
        let k = x[self.key];
        let at = self.sorted.partition_point(|&(v, _)| v <= k);
        self.sorted.insert(at, (k, self.sorted.len()));
        self.coordinates.extend_from_slice(x);
    }
}
