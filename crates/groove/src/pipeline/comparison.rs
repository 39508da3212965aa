//! The comparison of paper Table 4 and Figure 12 (docs/model.md §7): the optimum's curve and
//! figures against the base design as given, `radial`, `spiral70` and five random feasible
//! samples, with the % change of T_s, T_high, the mean power loss and the two rubbing speeds.

use wetclutch_optim::Rng;

use super::{
    stage_salt, BatchStep, ChangePct, ComparisonEntry, CurvePoint, EvaluatedGroove, GrooveSource,
    Halt, ModelFailure, ParetoDesign, PipelineError, Run, StageResult, RANDOM_BASELINES,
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

/// The knee's sweep (when the run has one) against the base design as given, radial, spiral70
/// and random feasible samples, as one batch (docs/model.md §7 "Comparison").
pub(super) fn compare(
    run: &Run,
    knee: Option<&ParetoDesign>,
    stages: &[StageResult],
) -> Result<Vec<ComparisonEntry>, Halt> {
    let r = run.request;
    let mut rng = Rng::new(r.seed ^ stage_salt("comparison"));
    let pool: Vec<&EvaluatedGroove> = stages
        .iter()
        .flat_map(|s| s.samples.iter())
        .filter(|s| s.feasible())
        .collect();
    let mut picks: Vec<usize> = (0..pool.len()).collect();
    rng.shuffle(&mut picks);
    let mut entries: Vec<(String, Option<GrooveVector>, GrooveSource)> = Vec::new();
    if let Some(knee) = knee {
        entries.push((
            "optimum".into(),
            Some(knee.design.variables),
            GrooveSource::Variables(knee.design.variables),
        ));
    }
    entries.extend([
        ("base".into(), run.base_point, GrooveSource::Base),
        ("radial".into(), None, GrooveSource::Radial),
        ("spiral70".into(), None, GrooveSource::Spiral70),
    ]);
    for (k, &i) in picks.iter().take(RANDOM_BASELINES).enumerate() {
        let v = pool[i].variables;
        entries.push((
            format!("random-{}", k + 1),
            Some(v),
            GrooveSource::Variables(v),
        ));
    }
    let evaluated = run.batches.ask(
        "comparison",
        BatchStep::Comparison,
        Detail::Report,
        run.formulation.rubbing,
        true,
        entries.iter().map(|e| e.2).collect(),
        (0.9, 1.0),
        "comparison",
    )?;
    let evaluated: Vec<(DesignMetrics, Vec<CurvePoint>)> = evaluated
        .into_iter()
        .map(|item| {
            let m = item.metrics.map_err(ModelFailure::into_error)?;
            let curve = item
                .curve
                .expect("a comparison result has its curves (checked)");
            Ok((m, curve))
        })
        .collect::<Result<_, PipelineError>>()?;
    let optimum = knee.map(|_| evaluated[0].0.clone());
    Ok(entries
        .into_iter()
        .zip(evaluated)
        .map(
            |((label, variables, _), (metrics, curve))| ComparisonEntry {
                optimum_change_pct: optimum.as_ref().map(|o| change(o, &metrics)),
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
            transient_contact_width_rpm: Some(0.0),
            transient_contact_width_is_bound: false,
            contact_area_coefficient: 0.8,
            constraints: Vec::new(),
            feasible: true,
            robust: None,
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
