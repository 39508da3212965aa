//! Tolerance studies and robust optimisation (issue 23 "Performance", docs/model.md §10): wall
//! time of
//!
//! 1. `study`: a 256-sample study of the `radial` preset over its 60-speed sweep (100…6000 rpm),
//!    four inputs varying (common-mode clearance, wobble, supply flow, oil temperature);
//! 2. `sensitivity`: the same with Sobol' indices, N·(d + 2) = 256·6 = 1536 sweeps;
//! 3. `robust`: the default optimisation (surrogate mode, sequential, 150 samples, population
//!    100, 200 generations) of the reference design with the same four tolerances, 32 samples
//!    per candidate, `p95` of both objectives, then the 256-sample study of every front design.
//!
//! Each runs through the job's own path (the stored request's `prepare`, then the executor's
//! study or the pipeline), `BENCH_RUNS` times (default 1: the robust run takes minutes) on all
//! cores; the median is printed. Arguments that do not start with `--` select cases by name:
//! `cargo bench --bench tolerance_studies -- study sensitivity`.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use wetclutch::jobs::tolerance_study::run_study;
use wetclutch::jobs::Progress;
use wetclutch::schema::optimization::OptimizationSettings;
use wetclutch::schema::robust::{sample_bases, TolerancesSettings, DEFAULT_STUDY_SAMPLES};
use wetclutch::schema::tolerance_study::SamplingMethod;
use wetclutch::schema::tolerances::DistributionSpec;
use wetclutch::schema::{
    DesignSpec, JobRequest, OptimizationJobRequest, Preset, ToleranceStudyJobRequest,
};
use wetclutch_groove::robust::study_fronts;
use wetclutch_groove::Statistic;

fn median(mut d: Vec<Duration>) -> Duration {
    d.sort();
    d[d.len() / 2]
}

/// The four inputs: ±0.01 mm common-mode clearance (sd), wobble 6–10 mrad, supply flow ±10 %,
/// oil at 35–45 °C.
fn inputs(design: &DesignSpec) -> BTreeMap<String, DistributionSpec> {
    let flow = design.operation.supply_flow_l_min;
    [
        (
            "geometry.clearance_mm",
            DistributionSpec::Normal {
                mean: None,
                sd: 0.01,
            },
        ),
        (
            "dynamics.wobble_mrad",
            DistributionSpec::Uniform {
                low: 6.0,
                high: 10.0,
            },
        ),
        (
            "operation.supply_flow_l_min",
            DistributionSpec::Uniform {
                low: 0.9 * flow,
                high: 1.1 * flow,
            },
        ),
        (
            "oil.temperature_c",
            DistributionSpec::Uniform {
                low: 35.0,
                high: 45.0,
            },
        ),
    ]
    .into_iter()
    .map(|(k, d)| (k.to_string(), d))
    .collect()
}

fn study(sensitivity: bool) -> ToleranceStudyJobRequest {
    let design = Preset::Radial.design();
    ToleranceStudyJobRequest {
        preset: Some(Preset::Radial),
        design_id: None,
        inputs: inputs(&design),
        design,
        from_rpm: None,
        to_rpm: None,
        step_rpm: None,
        speeds_rpm: None,
        samples: 256,
        method: SamplingMethod::Sobol,
        seed: 23,
        sensitivity,
    }
}

fn bench_study(name: &str, sensitivity: bool, runs: usize) {
    let plan = study(sensitivity)
        .prepare()
        .expect("the bench's study is valid");
    let mut times = Vec::new();
    for _ in 0..runs {
        let start = Instant::now();
        let artefacts = run_study(&plan, &Progress::default())
            .unwrap_or_else(|_| panic!("the {name} study runs"));
        times.push(start.elapsed());
        assert_eq!(artefacts.result.samples, 256);
    }
    println!(
        "{name}: median {:?} over {runs} run(s), {} speeds, sensitivity {sensitivity}",
        median(times),
        plan.speeds_rpm.len()
    );
}

fn bench_robust(runs: usize) {
    let design = DesignSpec::default();
    let mut settings = OptimizationSettings {
        tolerances: Some(TolerancesSettings {
            inputs: inputs(&design),
            samples: 32,
            study_samples: DEFAULT_STUDY_SAMPLES,
        }),
        ..OptimizationSettings::default()
    };
    for name in &settings.objectives.names {
        settings
            .objectives
            .statistics
            .insert(name.name().to_string(), Statistic::P95);
    }
    let request = OptimizationJobRequest {
        preset: None,
        design_id: None,
        design: design.clone(),
        settings,
    };
    let pipeline = request
        .prepare()
        .expect("the robust default request is valid");
    let t = request.settings.tolerances.as_ref().unwrap();
    let mut times = Vec::new();
    let mut fronts = 0;
    for _ in 0..runs {
        let start = Instant::now();
        let mut result = wetclutch_groove::optimize(&pipeline, &()).expect("the run completes");
        let search = start.elapsed();
        let samples = sample_bases(&t.inputs, &design, t.study_samples, 1).expect("study samples");
        study_fronts(&pipeline, &mut result, &samples, 1).expect("the studies run");
        times.push(start.elapsed());
        fronts = result.stages.iter().map(|s| s.pareto.len()).sum();
        println!(
            "  robust run: search {search:?}, {} true-model evaluations ×32 samples, {fronts} front designs studied",
            result.true_evaluations
        );
    }
    println!(
        "robust: median {:?} over {runs} run(s) (search and the front studies), {fronts} front designs",
        median(times)
    );
}

fn main() {
    let runs: usize = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let selected: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wanted = |name: &str| selected.is_empty() || selected.iter().any(|s| s == name);
    println!(
        "{} cores available",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    if wanted("study") {
        bench_study("study", false, runs);
    }
    if wanted("sensitivity") {
        bench_study("sensitivity", true, runs);
    }
    if wanted("robust") {
        bench_robust(runs);
    }
}
