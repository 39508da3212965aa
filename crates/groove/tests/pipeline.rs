//! The optimisation pipeline end to end on the true model (docs/model.md §7), at sizes small
//! enough for the test suite: artefact consistency, determinism across thread counts,
//! direct mode, cancellation and request validation.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, Grooves, ModelOptions, Pack};
use wetclutch_groove::metrics::ObjectiveSettings;
use wetclutch_groove::variables::GrooveVector;
use wetclutch_groove::{
    optimize, optimize_with, BatchResult, BatchStep, Evaluator, GrooveSource, InProcess,
    LimitRequest, LimitSource, Mode, Objective, OptimizationRequest, OptimizationResult, Outcome,
    PipelineError, PipelineObserver, Rejection, Report, RunOutcome, Strategy,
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
    // The rubbing-threshold constraints, each with a surrogate of its figure.
    let rubbing_outputs = r
        .constraints
        .iter()
        .filter(|c| c.contains("rubbing") || c.starts_with("transient"))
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
    // The base design's objectives, as the optimisers minimise them.
    let base = minimised(
        r,
        &r.objectives
            .iter()
            .map(|o| o.value(&r.base, r.settings.max_rpm))
            .collect::<Vec<_>>(),
    );
    let beats_base = |p: &wetclutch_groove::ParetoDesign| {
        p.design.feasible()
            && dominates(
                &minimised(r, p.design.objectives.as_ref().unwrap()),
                &base
                    .iter()
                    .map(|b| b - 1e-9 * b.abs().max(1.0))
                    .collect::<Vec<_>>(),
            )
    };
    for stage in &r.stages {
        for p in stage.pareto.iter().chain(&stage.rejected) {
            // Strictly better by more than rounding in one objective, no worse in any: within
            // rounding of the base itself, `beats_base` can only be stricter.
            if beats_base(p) {
                assert!(p.dominates_base, "{}: {:?}", stage.name, p.design.variables);
            }
            if p.dominates_base {
                assert!(p.design.feasible());
            }
        }
    }
    let last = r.final_stage();
    let expected_outcome = if last.pareto.is_empty() {
        Outcome::NoFeasibleDesign
    } else if last.pareto.iter().any(|p| p.dominates_base) {
        Outcome::Improved
    } else {
        Outcome::BaseIsBest
    };
    assert_eq!(r.outcome, expected_outcome);
    // Comparison: the optimum (only with a feasible front), the base as given, radial,
    // spiral70 and up to five random feasible samples.
    let labels: Vec<&str> = r.comparison.iter().map(|c| c.label.as_str()).collect();
    let references = ["base", "radial", "spiral70"];
    match &r.knee {
        Some(knee) => {
            assert_eq!(Some(knee), last.knee.map(|k| &last.pareto[k]));
            assert_eq!(labels[0], "optimum");
            assert_eq!(&labels[1..4], &references);
            assert!(r.hint.is_none());
        }
        None => {
            assert!(last.pareto.is_empty() && last.knee.is_none());
            assert_eq!(&labels[..3], &references);
            let hint = r
                .hint
                .as_ref()
                .expect("a run without a feasible design hints");
            assert_eq!(Some(&hint.design), last.fallback.as_ref());
            assert!(!hint.violated.is_empty());
        }
    }
    assert!(labels.len() <= 9);
    let optimum = r.comparison.iter().find(|c| c.label == "optimum");
    for c in &r.comparison {
        match optimum {
            Some(o) => {
                let expected = 100.0
                    * (o.metrics.peak_low_speed_torque_nm - c.metrics.peak_low_speed_torque_nm)
                    / c.metrics.peak_low_speed_torque_nm;
                let change = c.optimum_change_pct.expect("changes against the optimum");
                assert!((change.peak_low_speed_torque - expected).abs() < 1e-9);
            }
            None => assert_eq!(c.optimum_change_pct, None),
        }
        assert_eq!(c.curve.len(), 50, "100 rpm grid to 5000 rpm");
        assert!(c.metrics.sweep.is_some(), "{}", c.label);
        if c.label.starts_with("random") {
            assert!(c.metrics.feasible);
        }
    }
    // The base entry is the base design as given, swept by the engine itself.
    let base_entry = r.comparison.iter().find(|c| c.label == "base").unwrap();
    let mut design = request.base.clone();
    design.model.low_speed_max_rpm = request.settings.low_speed_max_rpm;
    let sweep = Pack::new(&design)
        .unwrap()
        .sweep(&ObjectiveSettings::default().report_grid(), &())
        .unwrap();
    assert_eq!(base_entry.curve.len(), sweep.points.len());
    for (c, p) in base_entry.curve.iter().zip(&sweep.points) {
        assert_eq!(
            (c.speed_rpm, c.torque_total_nm, c.torque_collision_nm),
            (p.speed_rpm, p.torque_total_nm, p.torque_collision_nm),
            "bit for bit"
        );
    }
    // The same figures as the run's base; its constraints are checked against the run's limits.
    let (a, b) = (&base_entry.metrics, &r.base);
    assert_eq!(
        (
            a.peak_low_speed_torque_nm,
            a.torque_high_nm,
            a.sustained_rubbing_rpm
        ),
        (
            b.peak_low_speed_torque_nm,
            b.torque_high_nm,
            b.sustained_rubbing_rpm
        )
    );
    assert_eq!(a.sweep, b.sweep);
    assert_eq!(a.transient_contact_width_rpm, b.transient_contact_width_rpm);
}

/// W_t from a design's reported bands, recomputed here: the widths of the bands that close
/// below max_rpm.
fn transient_width(m: &wetclutch_groove::DesignMetrics, max_rpm: f64) -> f64 {
    m.reported()
        .contact_bands
        .iter()
        .filter(|b| b.to_rpm < max_rpm)
        .map(|b| b.to_rpm - b.from_rpm)
        .sum()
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
            let width = transient_width(m, r.settings.max_rpm);
            assert_eq!(m.transient_contact_width_rpm, Some(width));
            if let Some(limit) = limits.transient_contact_max_rpm {
                assert!(
                    width <= limit,
                    "{}: transient contact over {width} rpm > {limit}",
                    stage.name
                );
            }
        }
    }
}

#[test]
fn sequential_surrogate_run_is_consistent_and_keeps_a_design_as_good_as_the_base() {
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
    // The guard's default: the base's own W_t, at least 25 rpm.
    assert_eq!(r.rubbing_limits.transient_source, LimitSource::BaseDesign);
    let base_width = transient_width(&r.base, 5000.0);
    assert_eq!(
        r.rubbing_limits.transient_contact_max_rpm,
        Some(base_width.max(25.0))
    );
    // The base's variables (the radial preset) are the first sample of the structure stage.
    let base_vector = GrooveVector::from_grooves(&Grooves::radial()).0;
    assert!(r.base_candidate.seeded, "{:?}", r.base_candidate.reason);
    assert_eq!(r.stages[0].samples[0].variables.0[..4], base_vector[..4]);
    // The base (radial, feasible under its own limits) is verified with the front, so the
    // front holds a design at least as good as it in both objectives.
    assert!(r.knee.as_ref().unwrap().design.feasible());
    let base = [r.base.peak_low_speed_torque_nm, r.base.torque_high_nm];
    assert!(
        r.final_stage().pareto.iter().any(|p| {
            let o = p.design.objectives.as_ref().unwrap();
            o[0] <= base[0] * (1.0 + 1e-9) && o[1] <= base[1] * (1.0 + 1e-9)
        }),
        "no front design is as good as the base {base:?}"
    );
}

#[test]
fn without_rubbing_limits_the_front_rubs_early_and_the_default_limit_stops_it() {
    let off = OptimizationRequest {
        critical_rubbing_min_rpm: LimitRequest::Off,
        sustained_rubbing_min_rpm: LimitRequest::Off,
        transient_contact_max_rpm: LimitRequest::Off,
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
    // And it buys a lower drag peak than radial's with it.
    let radial = unconstrained
        .comparison
        .iter()
        .find(|c| c.label == "radial")
        .unwrap();
    let change = radial
        .optimum_change_pct
        .expect("an optimum")
        .peak_low_speed_torque;
    assert!(
        change < 0.0,
        "the unconstrained knee's T_s against radial: {change:+.1} %"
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
    assert_eq!(r.constraints.len(), 8);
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
    fn progress(&self, _: f64, _: &Report<'_>) {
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
        (
            OptimizationRequest {
                transient_contact_max_rpm: LimitRequest::Rpm(-1.0),
                ..OptimizationRequest::default()
            },
            "constraints.transient_contact_max_rpm",
        ),
    ];
    for (request, field) in cases {
        match optimize(&request, &()) {
            Err(PipelineError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

/// An evaluator that answers every batch in process and keeps the designs of each batch it
/// was asked, in order.
#[derive(Default)]
struct Recording {
    batches: Mutex<Vec<(BatchStep, Vec<GrooveSource>)>>,
}

impl Evaluator for Recording {
    fn answer(
        &self,
        request: &OptimizationRequest,
        batch: &wetclutch_groove::EvaluationBatch,
        observer: &dyn PipelineObserver,
    ) -> Result<Option<BatchResult>, PipelineError> {
        self.batches
            .lock()
            .unwrap()
            .push((batch.id.step, batch.designs.clone()));
        InProcess.answer(request, batch, observer)
    }
}

fn run_recorded(request: &OptimizationRequest) -> (OptimizationResult, Recording) {
    let recording = Recording::default();
    match optimize_with(request, &recording, &()).expect("run completes") {
        RunOutcome::Finished(r) => (*r, recording),
        RunOutcome::Suspended(_) => unreachable!("the recording evaluator answers every batch"),
    }
}

#[test]
fn a_direct_joint_run_is_never_beaten_by_the_base_design_it_starts_from() {
    // The case: a direct joint 16 × 10 on the reference design.
    let request = OptimizationRequest {
        population: 16,
        generations: 10,
        ..small(Strategy::Joint, Mode::Direct, 11)
    };
    let (r, recording) = run_recorded(&request);
    check_consistency(&r, &request);
    assert_front_meets_rubbing_limits(&r);
    let base = GrooveVector::from_grooves(request.base.grooves.as_ref().unwrap());
    let batches = recording.batches.into_inner().unwrap();
    let (_, first) = batches
        .iter()
        .find(|(step, _)| *step == BatchStep::Generation { generation: 1 })
        .expect("the first generation was evaluated");
    assert_eq!(first.len(), 16);
    assert_eq!(first[0], GrooveSource::Variables(base));
    // No verified front design is dominated by the base design (elitism keeps it or better).
    let objectives = |m: &wetclutch_groove::DesignMetrics| {
        minimised(
            &r,
            &r.objectives
                .iter()
                .map(|o| o.value(m, r.settings.max_rpm))
                .collect::<Vec<_>>(),
        )
    };
    let base_objectives = objectives(&r.base);
    assert!(!r.final_stage().pareto.is_empty());
    for p in &r.final_stage().pareto {
        let o = objectives(p.design.metrics.as_ref().unwrap());
        assert!(!dominates(&base_objectives, &o), "{:?}", p.design.variables);
    }
    assert_ne!(r.outcome, Outcome::NoFeasibleDesign);
}

#[test]
fn a_run_without_a_feasible_design_says_so_and_has_no_optimum() {
    // ψ ≥ 0.99 cannot be met: the least groove area in the bounds, 12 grooves × 1.5 mm along
    // at least half the radial span (δ_r ≤ 0.5), is 12·1.5e-3·0.015 m² = 2.7e-4 m² of the
    // annulus π(0.100² − 0.070²) = 1.602e-2 m², so ψ ≤ 1 − 0.0169 = 0.983 for every design.
    let request = OptimizationRequest {
        limits: GrooveLimits {
            contact_area_min: 0.99,
            contact_area_max: 1.0,
            ..GrooveLimits::default()
        },
        samples: 20,
        population: 8,
        generations: 3,
        ..small(Strategy::Sequential, Mode::Surrogate, 2)
    };
    let r = optimize(&request, &()).expect("a run without a feasible design still succeeds");
    check_consistency(&r, &request);
    assert_eq!(r.outcome, Outcome::NoFeasibleDesign);
    assert!(r.knee.is_none());
    assert!(r.comparison.iter().all(|c| c.label != "optimum"));
    let hint = r.hint.expect("the least-violating design");
    assert!(
        hint.violated.contains(&"contact_area_min".to_string()),
        "{:?}",
        hint.violated
    );
}

#[test]
fn the_guard_holds_at_the_papers_sustained_limit_and_can_be_switched_off() {
    let guarded = OptimizationRequest {
        sustained_rubbing_min_rpm: LimitRequest::Rpm(3585.0),
        ..small(Strategy::Joint, Mode::Surrogate, 9)
    };
    let r = optimize(&guarded, &()).expect("run completes");
    check_consistency(&r, &guarded);
    assert!(r
        .constraints
        .contains(&"transient_contact_max_rpm".to_string()));
    let outputs = &r.stages[0].surrogate.as_ref().unwrap().outputs;
    assert!(outputs
        .iter()
        .any(|o| o.name == "transient_contact_width_log1p"));
    assert_front_meets_rubbing_limits(&r);

    let off = OptimizationRequest {
        transient_contact_max_rpm: LimitRequest::Off,
        ..guarded
    };
    let r = optimize(&off, &()).expect("run completes");
    check_consistency(&r, &off);
    assert_eq!(r.rubbing_limits.transient_source, LimitSource::Off);
    assert_eq!(r.rubbing_limits.transient_contact_max_rpm, None);
    assert!(!r
        .constraints
        .contains(&"transient_contact_max_rpm".to_string()));
}

#[test]
fn the_guards_default_for_radial_is_25_rpm_and_spiral70_meets_it() {
    // The full reference design: radial touches over 619–626 rpm (7 rpm), spiral70 over
    // 547–568 rpm (21 rpm); the default is max(7, 25).
    let request = OptimizationRequest {
        base: Design::default(),
        population: 4,
        generations: 1,
        ..small(Strategy::Joint, Mode::Direct, 1)
    };
    let r = optimize(&request, &()).expect("run completes");
    let base_width = transient_width(&r.base, 5000.0);
    assert!(base_width < 25.0, "radial's own W_t {base_width}");
    assert_eq!(r.rubbing_limits.transient_contact_max_rpm, Some(25.0));
    let spiral = r.comparison.iter().find(|c| c.label == "spiral70").unwrap();
    let width = transient_width(&spiral.metrics, 5000.0);
    assert!(width > 0.0 && width <= 25.0, "spiral70's W_t {width}");
    let guard = spiral
        .metrics
        .constraints
        .iter()
        .find(|c| c.name == "transient_contact_max_rpm")
        .expect("the comparison checks the guard");
    assert_eq!((guard.value, guard.violation), (Some(width), 0.0));
}

#[test]
fn a_smooth_base_is_compared_but_not_seeded() {
    let request = OptimizationRequest {
        base: Design {
            grooves: None,
            ..quick_base()
        },
        population: 4,
        generations: 1,
        ..small(Strategy::Joint, Mode::Direct, 1)
    };
    let r = optimize(&request, &()).expect("run completes");
    assert!(!r.base_candidate.seeded);
    assert!(r
        .base_candidate
        .reason
        .as_deref()
        .unwrap()
        .contains("smooth"));
    let base = r.comparison.iter().find(|c| c.label == "base").unwrap();
    assert_eq!(base.variables, None);
    check_consistency(&r, &request);
}
