//! The comparison of paper Table 4 and Figure 12 (MODEL.md §7): the optimum's curve and
//! figures against `radial`, `spiral70` and five random feasible samples, with the % change of
//! T_s, T_high, the mean power loss and the two rubbing speeds.

use rayon::prelude::*;
use std::sync::atomic::Ordering;
use wetclutch_engine::{Grooves, Pack, SweepError};
use wetclutch_optim::Rng;

use super::{
    stage_salt, ChangePct, ComparisonEntry, CurvePoint, EvaluatedGroove, ParetoDesign,
    PipelineError, Run, StageResult, RANDOM_BASELINES,
};
use crate::metrics::{DesignMetrics, Detail};
use crate::variables::GrooveVector;

/// 100·(optimum − other)/other.
fn pct(optimum: f64, other: f64) -> f64 {
    100.0 * (optimum - other) / other
}

fn change(optimum: &DesignMetrics, other: &DesignMetrics) -> ChangePct {
    let speed = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| pct(a, b));
    ChangePct {
        peak_low_speed_torque: pct(
            optimum.peak_low_speed_torque_nm,
            other.peak_low_speed_torque_nm,
        ),
        torque_high: pct(optimum.torque_high_nm, other.torque_high_nm),
        mean_power_loss: pct(
            optimum.reported().mean_power_loss_w,
            other.reported().mean_power_loss_w,
        ),
        critical_rubbing_speed: speed(optimum.critical_rubbing_rpm(), other.critical_rubbing_rpm()),
        sustained_rubbing_speed: speed(optimum.sustained_rubbing_rpm, other.sustained_rubbing_rpm),
    }
}

/// The knee's sweep against radial, spiral70 and random feasible samples.
pub(super) fn compare(
    run: &Run,
    knee: &ParetoDesign,
    stages: &[StageResult],
) -> Result<Vec<ComparisonEntry>, PipelineError> {
    let r = run.request;
    let f = run.formulation;
    let mut rng = Rng::new(r.seed ^ stage_salt("comparison"));
    let pool: Vec<&EvaluatedGroove> = stages
        .iter()
        .flat_map(|s| s.samples.iter())
        .filter(|s| s.feasible())
        .collect();
    let mut picks: Vec<usize> = (0..pool.len()).collect();
    rng.shuffle(&mut picks);
    let mut entries: Vec<(String, Option<GrooveVector>, Grooves)> = vec![
        (
            "optimum".into(),
            Some(knee.design.variables),
            knee.design.variables.grooves(&r.initial),
        ),
        ("radial".into(), None, Grooves::radial()),
        ("spiral70".into(), None, Grooves::spiral70()),
    ];
    for (k, &i) in picks.iter().take(RANDOM_BASELINES).enumerate() {
        let v = pool[i].variables;
        entries.push((format!("random-{}", k + 1), Some(v), v.grooves(&r.initial)));
    }
    let grid = f.settings.report_grid();
    let evaluated: Vec<(DesignMetrics, Vec<CurvePoint>)> = entries
        .par_iter()
        .map(|(_, _, grooves)| {
            run.check_cancel()?;
            run.evaluations.fetch_add(1, Ordering::Relaxed);
            let mut d = r.base.clone();
            d.model.low_speed_max_rpm = f.settings.low_speed_max_rpm;
            d.grooves = Some(grooves.clone());
            let m = f.metrics(&d, Detail::Report)?;
            let sweep = Pack::new(&d).map_err(SweepError::from)?.sweep(&grid, &())?;
            let curve = sweep
                .points
                .iter()
                .map(|p| CurvePoint {
                    speed_rpm: p.speed_rpm,
                    torque_total_nm: p.torque_total_nm,
                    torque_viscous_nm: p.torque_viscous_nm,
                    torque_collision_nm: p.torque_collision_nm,
                })
                .collect();
            Ok((m, curve))
        })
        .collect::<Result<_, PipelineError>>()?;
    let optimum = evaluated[0].0.clone();
    Ok(entries
        .into_iter()
        .zip(evaluated)
        .map(
            |((label, variables, _), (metrics, curve))| ComparisonEntry {
                optimum_change_pct: change(&optimum, &metrics),
                label,
                variables,
                metrics,
                curve,
            },
        )
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::SweepFigures;

    fn metrics(
        ts: f64,
        power: f64,
        critical: Option<f64>,
        sustained: Option<f64>,
    ) -> DesignMetrics {
        DesignMetrics {
            peak_low_speed_torque_nm: ts,
            peak_low_speed_rpm: 600.0,
            torque_high_nm: 1.0,
            sustained_rubbing_rpm: sustained,
            sweep: Some(SweepFigures {
                critical_rubbing_rpm: critical,
                contact_bands: Vec::new(),
                mean_power_loss_w: power,
            }),
            contact_area_coefficient: 0.8,
            constraints: Vec::new(),
            feasible: true,
        }
    }

    #[test]
    fn changes_are_percentages_of_the_other_design() {
        let c = change(
            &metrics(3.0, 300.0, Some(600.0), Some(3500.0)),
            &metrics(4.0, 400.0, Some(620.0), None),
        );
        assert_eq!(c.peak_low_speed_torque, -25.0);
        assert_eq!(c.mean_power_loss, -25.0);
        assert_eq!(c.torque_high, 0.0);
        assert!((c.critical_rubbing_speed.unwrap() - 100.0 * (-20.0 / 620.0)).abs() < 1e-12);
        assert_eq!(c.sustained_rubbing_speed, None);
    }
}
