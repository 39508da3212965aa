//! NSGA-II as both searches of a stage drive it (docs/model.md §7 stage 4): its configuration
//! from the request, the base design as a seed, progress and cancellation per generation, the
//! unique members of the first front, and the hypervolume reference point of its history.

use wetclutch_optim::{
    nsga2_batched, BatchEvaluator, BatchedError, Control, GenerationRecord, Individual,
    Nsga2Config, Problem,
};

use super::progress::Report;
use super::run::Halt;
use super::stage::Run;
use crate::problem::Stage;

impl Run<'_> {
    /// NSGA-II with each generation's batch asked of `evaluate`, progress per generation and
    /// cancellation between generations. Returns the unique members of the first front (the
    /// feasible ones, or, when none is feasible, the least-violating rank) and the history.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn nsga(
        &self,
        problem: &dyn Problem,
        stage: Stage,
        evaluate: &mut BatchEvaluator<'_, Halt>,
        seed: u64,
        reference: &[f64],
        span: (f64, f64),
        name: &str,
    ) -> Result<(Vec<Individual>, Vec<GenerationRecord>), Halt> {
        let r = self.request;
        let config = Nsga2Config {
            population: r.population,
            generations: r.generations,
            seed,
            hypervolume_reference: Some(reference.to_vec()),
            seeds: self.stage_seed(&stage).into_iter().collect(),
            ..Nsga2Config::default()
        };
        let generations = r.generations as f64;
        let result = nsga2_batched(problem, &config, evaluate, &mut |g| {
            let f = span.0 + (span.1 - span.0) * g.generation as f64 / generations;
            let message = generation_message(name, g, r.generations);
            self.observer.progress(
                f,
                &Report {
                    hypervolume: g.hypervolume,
                    ..Report::says(&message).in_stage(name).at(
                        g.generation,
                        r.generations,
                        "generation",
                    )
                },
            );
            if self.observer.cancelled() {
                Control::Cancel
            } else {
                Control::Continue
            }
        })
        .map_err(|e| match e {
            BatchedError::Optim(e) => Halt::from(e),
            BatchedError::Interrupted(halt) => halt,
        })?;
        let feasible = result.pareto_front();
        let first: Vec<&Individual> = if feasible.is_empty() {
            result.population.iter().filter(|i| i.rank == 0).collect()
        } else {
            feasible
        };
        let mut front: Vec<Individual> = Vec::new();
        for ind in first {
            if !front.iter().any(|f| f.x == ind.x) {
                front.push(ind.clone());
            }
        }
        front.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
        Ok((front, result.history))
    }
}

/// The progress message after an NSGA-II generation. It ends with the generation's
/// hypervolume when there is one (`…, hypervolume 0.0123`), so that a client can draw the
/// history live from the progress alone.
fn generation_message(stage: &str, g: &GenerationRecord, generations: usize) -> String {
    let mut message = format!(
        "{stage}: NSGA-II generation {} of {generations}",
        g.generation
    );
    if let Some(hv) = g.hypervolume {
        message.push_str(&format!(", hypervolume {hv}"));
    }
    message
}

/// Hypervolume reference point in minimised objectives: beyond the worst value of each by a
/// tenth of its magnitude (1.1 × the worst torque; for a negated rubbing speed, 0.9 × it).
pub(super) fn hypervolume_reference(minimised: &[Vec<f64>]) -> Vec<f64> {
    let m = minimised.first().map_or(0, Vec::len);
    (0..m)
        .map(|k| {
            let worst = minimised
                .iter()
                .map(|o| o[k])
                .fold(f64::NEG_INFINITY, f64::max);
            worst + 0.1 * worst.abs()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_point_lies_beyond_every_sample() {
        let samples = vec![vec![2.0, -3000.0], vec![4.0, -1000.0]];
        let r = hypervolume_reference(&samples);
        assert!(
            (r[0] - 4.4).abs() < 1e-12 && (r[1] + 900.0).abs() < 1e-9,
            "{r:?}"
        );
    }

    #[test]
    fn a_generation_message_carries_its_hypervolume_when_there_is_one() {
        let mut g = GenerationRecord {
            generation: 3,
            evaluations: 120,
            feasible: 10,
            front_size: 4,
            hypervolume: Some(0.25),
        };
        assert_eq!(
            generation_message("joint", &g, 50),
            "joint: NSGA-II generation 3 of 50, hypervolume 0.25"
        );
        g.hypervolume = None;
        assert_eq!(
            generation_message("joint", &g, 50),
            "joint: NSGA-II generation 3 of 50"
        );
    }
}
