//! NSGA-II against analytic Pareto fronts (MODEL.md §7; issue 4's bounds on the IGD).

use std::time::Instant;

use wetclutch_optim::testproblems::{Srn, Zdt, ZdtKind};
use wetclutch_optim::{igd, nsga2, Control, Nsga2Config, Nsga2Result};

fn run_zdt(kind: ZdtKind, seed: u64) -> (Nsga2Result, f64) {
    let problem = Zdt::new(kind, 30);
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        seed,
        hypervolume_reference: Some(vec![1.1, 1.1]),
        ..Default::default()
    };
    let result = nsga2(&problem, &config, &mut |_| Control::Continue).expect("valid run");
    let front: Vec<Vec<f64>> = result
        .pareto_front()
        .iter()
        .map(|i| i.objectives.clone())
        .collect();
    let d = igd(&front, &problem.pareto_front(1000)).expect("non-empty fronts");
    (result, d)
}

#[test]
fn zdt1_igd() {
    let start = Instant::now();
    let (result, d) = run_zdt(ZdtKind::Zdt1, 1);
    eprintln!("ZDT1 IGD = {d:.5} in {:?}", start.elapsed());
    assert!(d <= 0.006, "ZDT1 IGD {d}");
    assert_eq!(result.history.len(), 250);
    assert_eq!(result.evaluations, 25_000);
}

#[test]
fn zdt2_igd() {
    let (_, d) = run_zdt(ZdtKind::Zdt2, 1);
    eprintln!("ZDT2 IGD = {d:.5}");
    assert!(d <= 0.006, "ZDT2 IGD {d}");
}

#[test]
fn zdt3_igd() {
    let (_, d) = run_zdt(ZdtKind::Zdt3, 1);
    eprintln!("ZDT3 IGD = {d:.5}");
    assert!(d <= 0.008, "ZDT3 IGD {d}");
}
