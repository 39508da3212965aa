//! NSGA-II with caller-evaluated batches (`nsga2_batched`): a run interrupted at every
//! generation and started again with the answers so far replayed asks for the same designs and
//! ends exactly where the uninterrupted run ends; malformed answers are typed errors.

use wetclutch_optim::testproblems::Srn;
use wetclutch_optim::{
    nsga2, nsga2_batched, BatchedError, Control, EvaluationError, Nsga2Config, OptimError, Outcome,
    Problem,
};

fn config() -> Nsga2Config {
    Nsga2Config {
        population: 20,
        generations: 15,
        seed: 3,
        hypervolume_reference: Some(vec![300.0, 100.0]),
        ..Nsga2Config::default()
    }
}

/// One batch as first asked: its designs and the answers computed for it.
struct Recorded {
    designs: Vec<Vec<f64>>,
    outcomes: Vec<Outcome>,
}

#[test]
fn a_run_interrupted_at_every_batch_and_replayed_equals_the_uninterrupted_run() {
    let problem = Srn::default();
    let uninterrupted = nsga2(&problem, &config(), &mut |_| Control::Continue).expect("valid");
    let mut recorded: Vec<Recorded> = Vec::new();
    let mut restarts = 0;
    let replayed = loop {
        let mut batch = 0;
        // Earlier batches are answered from the record (and must ask for the same designs);
        // the first new batch is evaluated serially, recorded, and interrupts the run.
        let mut evaluate = |designs: &[Vec<f64>]| -> Result<Vec<Outcome>, usize> {
            let k = batch;
            batch += 1;
            if let Some(r) = recorded.get(k) {
                assert_eq!(
                    r.designs, designs,
                    "batch {k} asks for other designs on replay"
                );
                return Ok(r.outcomes.clone());
            }
            let outcomes = designs.iter().map(|x| problem.evaluate(x)).collect();
            recorded.push(Recorded {
                designs: designs.to_vec(),
                outcomes,
            });
            Err(k)
        };
        match nsga2_batched(&problem, &config(), &mut evaluate, &mut |_| {
            Control::Continue
        }) {
            Ok(result) => break result,
            Err(BatchedError::Interrupted(k)) => {
                assert_eq!(k, restarts, "each start stops at the next new batch");
                restarts += 1;
            }
            Err(BatchedError::Optim(e)) => panic!("{e}"),
        }
    };
    assert_eq!(replayed, uninterrupted);
    assert_eq!(restarts, uninterrupted.history.len());
    assert_eq!(
        recorded.iter().map(|r| r.designs.len()).sum::<usize>(),
        uninterrupted.evaluations
    );
}

#[test]
fn malformed_batch_answers_are_typed_errors() {
    let problem = Srn::default();
    let mut short = |designs: &[Vec<f64>]| -> Result<Vec<Outcome>, ()> {
        Ok(designs[1..].iter().map(|x| problem.evaluate(x)).collect())
    };
    match nsga2_batched(&problem, &config(), &mut short, &mut |_| Control::Continue) {
        Err(BatchedError::Optim(OptimError::InvalidData(m))) => {
            assert!(m.contains("19 evaluations for 20 designs"), "{m}")
        }
        other => panic!("{other:?}"),
    }
    let mut failing = |designs: &[Vec<f64>]| -> Result<Vec<Outcome>, ()> {
        Ok((0..designs.len())
            .map(|i| {
                if i >= 2 {
                    Err(EvaluationError(format!("design {i} refused")))
                } else {
                    problem.evaluate(&designs[i])
                }
            })
            .collect())
    };
    assert_eq!(
        nsga2_batched(&problem, &config(), &mut failing, &mut |_| {
            Control::Continue
        }),
        Err(BatchedError::Optim(OptimError::Evaluation {
            index: 2,
            message: "design 2 refused".into()
        }))
    );
}
