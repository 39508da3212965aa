//! Oil properties (docs/model.md §1): Walther/ASTM D341 viscosity and a linear density law.

/// An oil grade described by its kinematic viscosity at 40 and 100 °C and its density at 15 °C.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OilGrade {
    pub nu40_mm2_s: f64,
    pub nu100_mm2_s: f64,
    pub density15_kg_m3: f64,
}

const KELVIN: f64 = 273.15;

impl OilGrade {
    /// The reference ATF of docs/model.md §1.
    pub fn reference() -> Self {
        Self {
            nu40_mm2_s: 35.0,
            nu100_mm2_s: 7.5,
            density15_kg_m3: 850.0,
        }
    }

    /// Kinematic viscosity ν [mm²/s] at `temperature_c` by Walther/ASTM D341 (§1):
    /// log10(log10(ν + 0.7)) = A − B·log10(T_K), fitted through the 40 and 100 °C points.
    pub fn kinematic_viscosity_mm2_s(&self, temperature_c: f64) -> f64 {
        let walther = |nu: f64| (nu + 0.7).log10().log10();
        let (x40, x100) = ((40.0 + KELVIN).log10(), (100.0 + KELVIN).log10());
        let b = (walther(self.nu40_mm2_s) - walther(self.nu100_mm2_s)) / (x100 - x40);
        let a = walther(self.nu40_mm2_s) + b * x40;
        let w = a - b * (temperature_c + KELVIN).log10();
        10f64.powf(10f64.powf(w)) - 0.7
    }

    /// Density ρ(T) = ρ₁₅·(1 − 0.00065·(T − 15 °C)) (§1).
    pub fn density_kg_m3(&self, temperature_c: f64) -> f64 {
        self.density15_kg_m3 * (1.0 - 0.00065 * (temperature_c - 15.0))
    }

    /// Dynamic viscosity μ = ν·ρ with ν in m²/s (§1).
    pub fn dynamic_viscosity_pa_s(&self, temperature_c: f64) -> f64 {
        self.kinematic_viscosity_mm2_s(temperature_c) * 1e-6 * self.density_kg_m3(temperature_c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walther_fit_passes_through_both_grade_points() {
        let g = OilGrade::reference();
        assert!((g.kinematic_viscosity_mm2_s(40.0) - 35.0).abs() < 1e-9);
        assert!((g.kinematic_viscosity_mm2_s(100.0) - 7.5).abs() < 1e-9);
    }

    #[test]
    fn reference_oil_at_40c_matches_model_md() {
        // docs/model.md §1: μ(40 °C) ≈ 0.0293 Pa·s and ρ(40 °C) ≈ 836 kg/m³.
        let g = OilGrade::reference();
        let rho = 850.0 * (1.0 - 0.00065 * 25.0);
        assert!((g.density_kg_m3(40.0) - rho).abs() < 1e-12);
        assert!((g.dynamic_viscosity_pa_s(40.0) - 35e-6 * rho).abs() < 1e-12);
        assert!((g.dynamic_viscosity_pa_s(40.0) - 0.0293).abs() < 1e-4);
    }

    #[test]
    fn viscosity_falls_with_temperature() {
        let g = OilGrade::reference();
        let nus: Vec<f64> = [0.0, 20.0, 40.0, 70.0, 100.0, 130.0]
            .iter()
            .map(|&t| g.kinematic_viscosity_mm2_s(t))
            .collect();
        assert!(nus.windows(2).all(|w| w[0] > w[1]), "{nus:?}");
    }
}
