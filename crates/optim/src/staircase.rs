//! The non-dominated points of a 2-D set (minimisation), kept sorted: the building block of
//! the exact 3-D hypervolume (the cross-section of the dominated region at one f3) and of the
//! three-objective non-dominated sort (each front's members projected on (f2, f3)).

/// Mutually non-dominated points (a, b) in increasing a, hence strictly decreasing b, each
/// with a `tag` kept from the first point added at its place.
pub(crate) struct Staircase<T> {
    steps: Vec<(f64, f64, T)>,
}

impl<T: Copy> Staircase<T> {
    pub(crate) fn new() -> Self {
        Self { steps: Vec::new() }
    }

    /// Among the steps with a ≤ `a`, the one with the smallest b (the last of them).
    pub(crate) fn lowest_up_to(&self, a: f64) -> Option<&(f64, f64, T)> {
        let after = self.steps.partition_point(|s| s.0 <= a);
        after.checked_sub(1).map(|i| &self.steps[i])
    }

    /// Adds (a, b) unless a step dominates or equals it, removing the steps it dominates.
    pub(crate) fn insert(&mut self, a: f64, b: f64, tag: T) {
        if self.lowest_up_to(a).is_some_and(|s| s.1 <= b) {
            return;
        }
        // From the first step with a not below the new a, the steps whose b is not below the
        // new b are dominated by the new point (equal a with larger b included).
        let from = self.steps.partition_point(|s| s.0 < a);
        let to = from + self.steps[from..].partition_point(|s| s.1 >= b);
        self.steps.splice(from..to, [(a, b, tag)]);
    }

    /// The area dominated by the steps inside the box bounded by (`ra`, `rb`).
    pub(crate) fn area(&self, ra: f64, rb: f64) -> f64 {
        let mut area = 0.0;
        for (k, s) in self.steps.iter().enumerate() {
            let right = self.steps.get(k + 1).map_or(ra, |n| n.0);
            area += (right - s.0) * (rb - s.1);
        }
        area
    }
}
