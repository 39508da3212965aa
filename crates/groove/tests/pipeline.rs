//! The optimisation pipeline end to end on the true model (docs/model.md §7), at sizes small
//! enough for the test suite: artefact consistency, determinism across thread counts,
//! direct mode, cancellation and request validation.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use wetclutch_engine::{Design, ModelOptions};
use wetclutch_groove::{
    optimize, LimitRequest, LimitSource, Mode, Objective, OptimizationRequest, OptimizationResult,
    PipelineError, PipelineObserver, Rejection, Strategy,
};
use wetclutch_optim::dominates;

/// The reference design with a coarser grid and fewer revolutions, so a run takes seconds.
fn quick_base() -> Design {
    Design {
        model: ModelOptions {
            radial_nodes: 61,
            strips: 12,
            revolutions: 12,
            ..ModelOptions::default()
        },
        ..Design::default()
    }
}

fn small(strategy: Strategy, mode: Mode, seed: u64) -> OptimizationRequest {
    OptimizationRequest {
        base: quick_base(),
        strategy,
        mode,
        samples: 40,
        population: 16,
        generations: 12,
        seed,
        ..OptimizationRequest::default()
    }
}

/// The objectives the optimisers minimise (maximised ones negated).
fn minimised(r: &OptimizationResult, values: &[f64]) -> Vec<f64> {
    r.objectives
        .iter()
        .zip(values)
        .map(|(o, &v)| if o.is_maximised() { -v } else { v })
        .collect()
}

fn check_consistency(r: &OptimizationResult, request: &OptimizationRequest) {
    let k = request.objectives.len();
    let rubbing_outputs = r
        .constraints
        .iter()
        .filter(|c| c.contains("rubbing"))
        .count();
    for stage in &r.stages {
        if request.mode == Mode::Surrogate {
            assert_eq!(stage.samples.len(), request.samples, "{}", stage.name);
            let outputs = &stage.surrogate.as_ref().expect("surrogate report").outputs;
            assert_eq!(outputs.len(), k + rubbing_outputs);
            assert!(outputs[..k].iter().all(|o| o.role == "objective"));
            assert!(outputs[k..].iter().all(|o| o.role == "constraint"));
            let s = stage.sensitivity.as_ref().expect("sensitivity");
            assert_eq!(s.values.src.len(), k + rubbing_outputs);
            assert_eq!(s.values.src[0].len(), stage.variables.len());
            assert_eq!(stage.scalarised.len(), k + 1);
        }
        assert_eq!(stage.hypervolume_reference.len(), k);
        match stage.knee {
            Some(knee) => assert!(knee < stage.pareto.len()),
            None => assert!(stage.pareto.is_empty() && stage.fallback.is_some()),
        }
        assert!(stage.history.len() <= request.generations);
        let v = &stage.verification;
        assert_eq!(v.candidates, stage.pareto.len() + stage.rejected.len());
        assert_eq!(v.on_front, stage.pareto.len());
        assert_eq!(v.infeasible + v.dominated + v.invalid, stage.rejected.len());
        let front: Vec<Vec<f64>> = stage
            .pareto
            .iter()
            .map(|p| minimised(r, p.design.objectives.as_ref().expect("evaluated")))
            .collect();
        for (i, p) in stage.pareto.iter().enumerate() {
            let m = p
                .design
                .metrics
                .as_ref()
                .expect("front designs are evaluated");
            assert!(m.feasible, "front designs are feasible on the true model");
            assert!(
                m.sweep.is_some(),
                "front designs have their reporting sweep"
            );
            assert_eq!(p.rejected, None);
            // Non-dominated on the true metrics.
            assert!(front.iter().all(|q| !dominates(q, &front[i])));
            if let (Some(s), Some(e)) = (&p.surrogate_objectives, &p.relative_error) {
                let t = p.design.objectives.as_ref().unwrap();
                for j in 0..k {
                    assert!((e[j] - (s[j] - t[j]) / t[j]).abs() < 1e-12);
                }
            }
        }
        if let Some(f) = &stage.fallback {
            assert!(f.design.metrics.as_ref().unwrap().sweep.is_some());
        }
        for p in &stage.rejected {
            match p.rejected.expect("marked") {
                Rejection::Infeasible => assert!(!p.design.feasible()),
                Rejection::Invalid => assert!(p.design.metrics.is_none()),
                Rejection::Dominated => {
                    let o = minimised(r, p.design.objectives.as_ref().unwrap());
                    assert!(front.iter().any(|q| dominates(q, &o)));
                }
            }
        }
        // Candidates come from NSGA-II's first front (rank 0).
        assert!(stage.pareto.iter().all(|p| p.rank == 0));
    }
    // Comparison: optimum, radial, spiral70 and up to five random feasible samples.
    let labels: Vec<&str> = r.comparison.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(&labels[..3], &["optimum", "radial", "spiral70"]);
    assert!(labels.len() <= 8);
    let optimum = &r.comparison[0];
    assert_eq!(optimum.optimum_change_pct.peak_low_speed_torque, 0.0);
    for c in &r.comparison {
        let expected = 100.0
            * (optimum.metrics.peak_low_speed_torque_nm - c.metrics.peak_low_speed_torque_nm)
            / c.metrics.peak_low_speed_torque_nm;
        assert!((c.optimum_change_pct.peak_low_speed_torque - expected).abs() < 1e-9);
        assert_eq!(c.curve.len(), 50, "100 rpm grid to 5000 rpm");
        assert!(c.metrics.sweep.is_some(), "{}", c.label);
        if c.label.starts_with("random") {
            assert!(c.metrics.feasible);
        }
    }
    assert_eq!(r.final_stage().answer(), &r.knee);
}

/// Every served front design meets the run's rubbing limits on the true model.
fn assert_front_meets_rubbing_limits(r: &OptimizationResult) {
    let limits = r.rubbing_limits;
    for stage in &r.stages {
        for p in &stage.pareto {
            let m = p.design.metrics.as_ref().unwrap();
            if let (Some(limit), Some(s)) =
                (limits.sustained_rubbing_min_rpm, m.sustained_rubbing_rpm)
            {
                assert!(
                    s >= limit,
                    "{}: sustained rubbing from {s} < {limit}",
                    stage.name
                );
            }
            if let (Some(limit), Some(c)) =
                (limits.critical_rubbing_min_rpm, m.critical_rubbing_rpm())
            {
                assert!(c >= limit, "{}: first contact at {c} < {limit}", stage.name);
            }
        }
    }
}

#[test]
fn sequential_surrogate_run_is_consistent_and_beats_radial_on_peak_torque() {
    let request = small(Strategy::Sequential, Mode::Surrogate, 7);
    let r = optimize(&request, &()).expect("run completes");
    assert_eq!(r.stages.len(), 2);
    assert_eq!(r.stages[0].variables.len(), 4);
    assert_eq!(r.stages[1].variables.len(), 4);
    // The profile stage keeps the structure of the first stage's knee.
    let structure = &r.stages[0].answer().design.variables.0[..4];
    assert!(r.stages[1]
        .pareto
        .iter()
        .all(|p| &p.design.variables.0[..4] == structure));
    check_consistency(&r, &request);
    // The default limit is the base design's own sustained rubbing speed.
    assert_eq!(r.rubbing_limits.sustained_source, LimitSource::BaseDesign);
    assert_eq!(
        r.rubbing_limits.sustained_rubbing_min_rpm,
        r.base.sustained_rubbing_rpm
    );
    assert_eq!(r.rubbing_limits.critical_source, LimitSource::Off);
    assert_front_meets_rubbing_limits(&r);
    let radial = r.comparison.iter().find(|c| c.label == "radial").unwrap();
    assert!(r.knee.design.feasible());
    assert!(
        radial.optimum_change_pct.peak_low_speed_torque < 0.0,
        "knee T_s {} vs radial {}",
        r.comparison[0].metrics.peak_low_speed_torque_nm,
        radial.metrics.peak_low_speed_torque_nm
    );
}

#[test]
fn without_rubbing_limits_the_front_rubs_early_and_the_default_limit_stops_it() {
    let off = OptimizationRequest {
        critical_rubbing_min_rpm: LimitRequest::Off,
        sustained_rubbing_min_rpm: LimitRequest::Off,
        ..small(Strategy::Sequential, Mode::Surrogate, 7)
    };
    let unconstrained = optimize(&off, &()).expect("run completes");
    check_consistency(&unconstrained, &off);
    let base_onset = unconstrained
        .base
        .sustained_rubbing_rpm
        .expect("the radial base design rubs below 5000 rpm");
    let earlier = |r: &OptimizationResult| {
        r.final_stage()
            .pareto
            .iter()
            .filter(|p| {
                p.design
                    .metrics
                    .as_ref()
                    .and_then(|m| m.sustained_rubbing_rpm)
                    .is_some_and(|s| s < base_onset)
            })
            .count()
    };
    assert!(
        earlier(&unconstrained) > 0,
        "without limits the optimiser trades the rubbing threshold away"
    );
    let default = small(Strategy::Sequential, Mode::Surrogate, 7);
    let constrained = optimize(&default, &()).expect("run completes");
    check_consistency(&constrained, &default);
    assert_eq!(earlier(&constrained), 0);
    assert_front_meets_rubbing_limits(&constrained);
}

#[test]
fn both_rubbing_limits_are_met_by_the_served_front() {
    let request = OptimizationRequest {
        critical_rubbing_min_rpm: LimitRequest::Rpm(300.0),
        sustained_rubbing_min_rpm: LimitRequest::Rpm(3000.0),
        ..small(Strategy::Joint, Mode::Surrogate, 5)
    };
    let r = optimize(&request, &()).expect("run completes");
    assert_eq!(r.rubbing_limits.critical_rubbing_min_rpm, Some(300.0));
    assert_eq!(r.rubbing_limits.sustained_rubbing_min_rpm, Some(3000.0));
    assert_eq!(r.constraints.len(), 7);
    check_consistency(&r, &request);
    assert_front_meets_rubbing_limits(&r);
}

#[test]
fn three_objectives_are_deterministic_on_one_and_two_threads() {
    let request = OptimizationRequest {
        objectives: vec![
            Objective::PeakLowSpeedTorque,
            Objective::TorqueHigh,
            Objective::CriticalRubbingSpeed,
        ],
        ..small(Strategy::Joint, Mode::Surrogate, 4)
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| optimize(&request, &()).expect("run completes"))
    };
    let (a, b) = (run(1), run(2));
    check_consistency(&a, &request);
    assert!(a
        .final_stage()
        .history
        .iter()
        .all(|g| g.hypervolume.is_some()));
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn same_seed_gives_identical_results_on_one_and_two_threads() {
    let request = small(Strategy::Joint, Mode::Surrogate, 3);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| optimize(&request, &()).expect("run completes"))
    };
    let (a, b) = (run(1), run(2));
    check_consistency(&a, &request);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn direct_mode_runs_nsga_on_the_true_model() {
    // Narrow offsets keep most random profiles feasible, so a tiny population finds some.
    let request = OptimizationRequest {
        population: 8,
        generations: 4,
        bounds: wetclutch_groove::GrooveBounds {
            offset_deg: [-8.0, 8.0],
            ..Default::default()
        },
        ..small(Strategy::Joint, Mode::Direct, 5)
    };
    let r = optimize(&request, &()).expect("run completes");
    let stage = r.final_stage();
    assert!(stage.samples.is_empty() && stage.surrogate.is_none());
    assert!(stage
        .pareto
        .iter()
        .all(|p| p.surrogate_objectives.is_none()));
    assert!(r.true_evaluations >= 8);
    check_consistency(&r, &request);
}

struct CancelAfter {
    calls: AtomicUsize,
    after: usize,
    fired: AtomicBool,
}

impl PipelineObserver for CancelAfter {
    fn progress(&self, _: f64, _: &str) {
        if self.calls.fetch_add(1, Ordering::Relaxed) + 1 >= self.after {
            self.fired.store(true, Ordering::Relaxed);
        }
    }
    fn cancelled(&self) -> bool {
        self.fired.load(Ordering::Relaxed)
    }
}

#[test]
fn cancellation_stops_the_run() {
    let observer = CancelAfter {
        calls: AtomicUsize::new(0),
        after: 5,
        fired: AtomicBool::new(false),
    };
    let r = optimize(&small(Strategy::Joint, Mode::Surrogate, 1), &observer);
    assert_eq!(r.unwrap_err(), PipelineError::Cancelled);
}

#[test]
fn bad_requests_name_the_field() {
    let cases = [
        (
            OptimizationRequest {
                samples: 3,
                ..OptimizationRequest::default()
            },
            "samples",
        ),
        (
            OptimizationRequest {
                population: 2,
                ..OptimizationRequest::default()
            },
            "population",
        ),
        (
            OptimizationRequest {
                generations: 0,
                ..OptimizationRequest::default()
            },
            "generations",
        ),
        (
            OptimizationRequest {
                bounds: wetclutch_groove::GrooveBounds {
                    groove_depth_mm: [0.8, 0.2],
                    ..Default::default()
                },
                ..OptimizationRequest::default()
            },
            "bounds.groove_depth_mm",
        ),
        (
            OptimizationRequest {
                objectives: vec![Objective::TorqueHigh],
                ..OptimizationRequest::default()
            },
            "objectives.names",
        ),
        (
            OptimizationRequest {
                objectives: vec![Objective::TorqueHigh, Objective::TorqueHigh],
                ..OptimizationRequest::default()
            },
            "objectives.names",
        ),
        (
            OptimizationRequest {
                objectives: Objective::ALL.to_vec(),
                ..OptimizationRequest::default()
            },
            "objectives.names",
        ),
        (
            OptimizationRequest {
                sustained_rubbing_min_rpm: LimitRequest::Rpm(5001.0),
                ..OptimizationRequest::default()
            },
            "constraints.sustained_rubbing_min_rpm",
        ),
        (
            OptimizationRequest {
                critical_rubbing_min_rpm: LimitRequest::Rpm(-1.0),
                ..OptimizationRequest::default()
            },
            "constraints.critical_rubbing_min_rpm",
        ),
    ];
    for (request, field) in cases {
        match optimize(&request, &()) {
            Err(PipelineError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}
