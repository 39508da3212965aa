//! The optimisation pipeline of MODEL.md §7 (in progress).
