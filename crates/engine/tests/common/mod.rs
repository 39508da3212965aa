//! Seeded random designs for the whole-model tests: valid engine designs spread over the
//! ranges an engineer would use (docs/model.md §8 varied), drawn without any external crate so that
//! a seed gives the same designs everywhere.

#![allow(dead_code)] // each test binary uses a part of this module

use wetclutch_engine::oil::OilGrade;
use wetclutch_engine::{
    Design, Dynamics, Geometry, Grooves, InitialProfile, ModelOptions, Oil, Pack,
};

/// SplitMix64: a small, well-mixed generator (Steele, Lea & Flood 2014).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// Uniform in lo..=hi.
    pub fn int(&mut self, lo: u32, hi: u32) -> u32 {
        lo + (self.next_u64() % u64::from(hi - lo + 1)) as u32
    }

    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

/// A random valid design on a coarse grid (`radial_nodes`, `strips`): clearances 0.1–0.4 mm
/// (a third of them an unequal measured list, ±30 %), 1–4 plates, smooth (15 %) or grooved
/// (8–40 grooves, 0.2–0.8 mm deep, 1.5–4 mm wide, dam 0–0.5, radial or spiral70 profile,
/// offsets ±30°), an oil grade of ν₄₀ 20–60 mm²/s at 20–100 °C, unbalance 2–15 mrad, contact
/// stiffness 1e7–2e8 N/m, pumping coefficient 0.03–0.2. Designs the engine rejects (a groove
/// fraction γ ≥ 1) are drawn again.
pub fn random_design(rng: &mut Rng, radial_nodes: usize, strips: usize) -> Design {
    loop {
        let plates = rng.int(1, 4);
        let h0 = rng.uniform(0.1e-3, 0.4e-3);
        let clearances_m = rng.chance(1.0 / 3.0).then(|| {
            (0..2 * plates)
                .map(|_| h0 * rng.uniform(0.7, 1.3))
                .collect::<Vec<_>>()
        });
        let grooves = (!rng.chance(0.15)).then(|| Grooves {
            count: rng.int(8, 40),
            depth_m: rng.uniform(0.2e-3, 0.8e-3),
            width_m: rng.uniform(1.5e-3, 4.0e-3),
            dam_ratio: rng.uniform(0.0, 0.5),
            initial: if rng.chance(0.5) {
                InitialProfile::Radial
            } else {
                InitialProfile::Spiral70
            },
            offsets_rad: std::array::from_fn(|_| rng.uniform(-30.0, 30.0).to_radians()),
        });
        let nu40 = rng.uniform(20.0, 60.0);
        let grade = OilGrade {
            nu40_mm2_s: nu40,
            nu100_mm2_s: nu40 * rng.uniform(0.15, 0.3),
            density15_kg_m3: rng.uniform(820.0, 880.0),
        };
        let temperature_c = rng.uniform(20.0, 100.0);
        let design = Design {
            geometry: Geometry {
                friction_plates: plates,
                clearance_m: h0,
                clearances_m,
                ..Geometry::default()
            },
            grooves,
            oil: Oil {
                viscosity_pa_s: grade.dynamic_viscosity_pa_s(temperature_c),
                density_kg_m3: grade.density_kg_m3(temperature_c),
                ..Oil::default()
            },
            dynamics: Dynamics {
                wobble_rad: rng.uniform(2e-3, 15e-3),
                contact_stiffness_n_m: 10f64.powf(rng.uniform(7.0, 8.3)),
                ..Dynamics::default()
            },
            model: ModelOptions {
                pump_coefficient: rng.uniform(0.03, 0.2),
                radial_nodes,
                strips,
                ..ModelOptions::default()
            },
            ..Design::default()
        };
        if Pack::new(&design).is_ok() {
            return design;
        }
    }
}
