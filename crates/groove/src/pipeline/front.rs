//! Verification of a stage's candidates (docs/model.md §7 stage 5): the true model decides. The
//! served front is the non-dominated subset of the feasible verified designs on their true
//! objectives; the others are kept with the reason they are not on it. The knee is the front
//! member nearest the ideal point in objectives normalised over the front.

use wetclutch_optim::{dominates, knee_index};

use super::{ParetoDesign, Rejection, VerificationSummary};
use crate::problem::Formulation;

/// A stage's verified candidates, classified.
pub(super) struct Verified {
    pub front: Vec<ParetoDesign>,
    pub rejected: Vec<ParetoDesign>,
    pub summary: VerificationSummary,
    pub knee: Option<usize>,
    pub fallback: Option<ParetoDesign>,
}

/// Classifies `candidates` on their true metrics (module docs).
pub(super) fn classify(candidates: Vec<ParetoDesign>, formulation: &Formulation) -> Verified {
    let minimised = |p: &ParetoDesign| {
        p.design
            .objectives
            .as_ref()
            .map(|v| formulation.minimised(v))
    };
    let feasible: Vec<Vec<f64>> = candidates
        .iter()
        .filter(|p| p.design.feasible())
        .filter_map(minimised)
        .collect();
    let mut summary = VerificationSummary {
        candidates: candidates.len(),
        ..VerificationSummary::default()
    };
    let fallback = feasible
        .is_empty()
        .then(|| {
            candidates
                .iter()
                .min_by(|a, b| {
                    a.design
                        .total_violation()
                        .total_cmp(&b.design.total_violation())
                })
                .cloned()
        })
        .flatten();
    let (mut front, mut rejected) = (Vec::new(), Vec::new());
    for mut p in candidates {
        let reason = match minimised(&p) {
            None => Some(Rejection::Invalid),
            Some(_) if !p.design.feasible() => Some(Rejection::Infeasible),
            Some(o) if feasible.iter().any(|q| dominates(q, &o)) => Some(Rejection::Dominated),
            Some(_) => None,
        };
        match reason {
            None => {
                summary.on_front += 1;
                front.push(p);
            }
            Some(r) => {
                match r {
                    Rejection::Invalid => summary.invalid += 1,
                    Rejection::Infeasible => summary.infeasible += 1,
                    Rejection::Dominated => summary.dominated += 1,
                }
                p.rejected = Some(r);
                rejected.push(p);
            }
        }
    }
    let key = |p: &ParetoDesign| minimised(p).map_or(f64::INFINITY, |o| o[0]);
    front.sort_by(|a, b| key(a).total_cmp(&key(b)));
    let objectives: Vec<Vec<f64>> = front.iter().filter_map(minimised).collect();
    let knee = knee_index(&objectives).ok();
    Verified {
        front,
        rejected,
        summary,
        knee,
        fallback,
    }
}

/// After the front's reporting sweep: a front design whose reported figures fail a constraint
/// (its transient width from the sweep's bands above the guard, where the search level's band
/// search said otherwise) leaves the front as infeasible, and the knee is taken again, so that
/// nothing on a served front contradicts its own reported figures.
pub(super) fn recheck_on_report(verified: &mut Verified, formulation: &Formulation) {
    if verified.front.iter().all(|p| p.design.feasible()) {
        return;
    }
    let (front, failed): (Vec<ParetoDesign>, Vec<ParetoDesign>) =
        std::mem::take(&mut verified.front)
            .into_iter()
            .partition(|p| p.design.feasible());
    for mut p in failed {
        p.rejected = Some(Rejection::Infeasible);
        verified.summary.on_front -= 1;
        verified.summary.infeasible += 1;
        verified.rejected.push(p);
    }
    let objectives: Vec<Vec<f64>> = front
        .iter()
        .filter_map(|p| {
            p.design
                .objectives
                .as_ref()
                .map(|v| formulation.minimised(v))
        })
        .collect();
    verified.knee = knee_index(&objectives).ok();
    if front.is_empty() {
        // Nothing feasible is left: the stage's answer is its least-violating design.
        verified.fallback = verified
            .rejected
            .iter()
            .min_by(|a, b| {
                a.design
                    .total_violation()
                    .total_cmp(&b.design.total_violation())
            })
            .cloned();
    }
    verified.front = front;
}
