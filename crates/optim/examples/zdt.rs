//! Wall time and IGD of NSGA-II on ZDT1–3 (30 variables, population 100, 250 generations) over
//! five seeds, for comparison with pymoo 0.6.2 (median IGD 0.0047, 0.0048, 0.0056; about 1 s
//! per run). Run with `cargo run --release -p wetclutch-optim --example zdt`.

use std::time::Instant;

use wetclutch_optim::testproblems::{Zdt, ZdtKind};
use wetclutch_optim::{igd, nsga2, Control, Nsga2Config, OptimError};

fn main() -> Result<(), OptimError> {
    println!("rayon threads: {}", rayon::current_num_threads());
    for kind in [ZdtKind::Zdt1, ZdtKind::Zdt2, ZdtKind::Zdt3] {
        let problem = Zdt::new(kind, 30);
        let reference = problem.pareto_front(1000);
        let mut igds = Vec::new();
        let mut times = Vec::new();
        for seed in 1..=5 {
            let config = Nsga2Config {
                generations: 250,
                seed,
                ..Default::default()
            };
            let start = Instant::now();
            let result = nsga2(&problem, &config, &mut |_| Control::Continue)?;
            times.push(start.elapsed().as_secs_f64());
            let front: Vec<Vec<f64>> = result
                .pareto_front()
                .iter()
                .map(|i| i.objectives.clone())
                .collect();
            igds.push(igd(&front, &reference)?);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let shown: Vec<String> = igds.iter().map(|d| format!("{d:.5}")).collect();
        println!(
            "{kind:?}: IGD per seed [{}], median {:.5}; median wall time {:.3} s",
            shown.join(", "),
            median(&mut igds.clone()),
            median(&mut times)
        );
    }
    Ok(())
}
