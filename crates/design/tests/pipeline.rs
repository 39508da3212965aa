//! The optimisation pipeline end to end on the true model (MODEL.md §7), at sizes small
//! enough for the test suite: artefact consistency, determinism across thread counts,
//! direct mode, cancellation and request validation.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use wetclutch_design::{
    optimize, Mode, OptimizationRequest, OptimizationResult, PipelineError, PipelineObserver,
    Strategy,
};
use wetclutch_engine::{Design, ModelOptions};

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

fn check_consistency(r: &OptimizationResult, request: &OptimizationRequest) {
    for stage in &r.stages {
        if request.mode == Mode::Surrogate {
            assert_eq!(stage.samples.len(), request.samples, "{}", stage.name);
            let q = &stage.surrogate.as_ref().expect("surrogate report").quality;
            assert_eq!(q.len(), 2);
            let s = stage.sensitivity.as_ref().expect("sensitivity");
            assert_eq!(s.values.src.len(), 2);
            assert_eq!(s.values.src[0].len(), stage.variables.len());
            assert_eq!(stage.scalarised.len(), 3);
        }
        assert!(!stage.pareto.is_empty());
        assert!(stage.knee < stage.pareto.len());
        assert!(stage.history.len() <= request.generations);
        for p in &stage.pareto {
            let m = p
                .design
                .metrics
                .as_ref()
                .expect("front designs are evaluated");
            assert!(m.feasible, "front designs are feasible");
            if let (Some(s), Some(e)) = (p.surrogate_objectives, p.relative_error) {
                let t = p.design.objectives().unwrap();
                for k in 0..2 {
                    assert!((e[k] - (s[k] - t[k]) / t[k]).abs() < 1e-12);
                }
            }
        }
        // The front is non-dominated on its surrogate values (NSGA-II rank 0).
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
        if c.label.starts_with("random") {
            assert!(c.metrics.feasible);
        }
    }
    let knee = r.final_stage().pareto[r.final_stage().knee].clone();
    assert_eq!(knee, r.knee);
}

#[test]
fn sequential_surrogate_run_is_consistent_and_beats_radial_on_peak_torque() {
    let request = small(Strategy::Sequential, Mode::Surrogate, 7);
    let r = optimize(&request, &()).expect("run completes");
    assert_eq!(r.stages.len(), 2);
    assert_eq!(r.stages[0].variables.len(), 4);
    assert_eq!(r.stages[1].variables.len(), 4);
    // The profile stage keeps the structure of the first stage's knee.
    let structure = &r.stages[0].pareto[r.stages[0].knee].design.variables.0[..4];
    assert!(r.stages[1]
        .pareto
        .iter()
        .all(|p| &p.design.variables.0[..4] == structure));
    check_consistency(&r, &request);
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
        bounds: wetclutch_design::GrooveBounds {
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
                bounds: wetclutch_design::GrooveBounds {
                    groove_depth_mm: [0.8, 0.2],
                    ..Default::default()
                },
                ..OptimizationRequest::default()
            },
            "bounds.groove_depth_mm",
        ),
    ];
    for (request, field) in cases {
        match optimize(&request, &()) {
            Err(PipelineError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}
