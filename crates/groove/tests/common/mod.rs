//! Requests shared by the integration tests of the evaluation seam: small budgets on a coarse
//! model, so that a whole run takes seconds.

use wetclutch_engine::{Design, ModelOptions};
use wetclutch_groove::{GrooveBounds, Mode, OptimizationRequest, Strategy};

/// The reference design on a coarse grid with few revolutions.
pub fn quick_base() -> Design {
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

/// Both stages in surrogate mode: 40 samples, population 16, 12 generations.
pub fn surrogate_sequential() -> OptimizationRequest {
    OptimizationRequest {
        base: quick_base(),
        strategy: Strategy::Sequential,
        mode: Mode::Surrogate,
        samples: 40,
        population: 16,
        generations: 12,
        seed: 7,
        ..OptimizationRequest::default()
    }
}

/// NSGA-II on the true model, population 8, 4 generations; narrow offsets keep most random
/// profiles feasible.
pub fn direct_joint() -> OptimizationRequest {
    OptimizationRequest {
        base: quick_base(),
        strategy: Strategy::Joint,
        mode: Mode::Direct,
        samples: 40,
        population: 8,
        generations: 4,
        seed: 5,
        bounds: GrooveBounds {
            offset_deg: [-8.0, 8.0],
            ..Default::default()
        },
        ..OptimizationRequest::default()
    }
}
