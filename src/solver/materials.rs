//! Per-phase material properties (seed §4.1; docs/model.md §3).

use super::meso::Phase;

/// Properties of one phase. Stiffness and strength are used by the mechanics; the diffusivity
/// is the scheme's mortar Dh times `diffusivity_ratio`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseMaterial {
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Tensile strength σt (Pa); `None` for a phase that never fails (aggregate).
    pub tensile_strength_pa: Option<f64>,
    /// Shrinkage coefficient as a multiple of the scheme's α (1 for mortar and ITZ, 0 for
    /// aggregates, which do not shrink).
    pub shrinkage_ratio: f64,
    /// Diffusivity as a multiple of the scheme's Dh (mortar 1, ITZ 2, aggregate 0.01).
    pub diffusivity_ratio: f64,
    /// Density (kg/m³).
    pub density_kg_m3: f64,
    /// Fracture energy G_f (N/m = J/m²) of the crack-band model (docs/model.md §7); unused by
    /// a phase that never fails.
    pub fracture_energy_n_per_m: f64,
}

/// The three phases' materials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Materials {
    pub mortar: PhaseMaterial,
    pub itz: PhaseMaterial,
    pub aggregate: PhaseMaterial,
}

impl Materials {
    pub fn of(&self, phase: Phase) -> &PhaseMaterial {
        match phase {
            Phase::Mortar => &self.mortar,
            Phase::Itz => &self.itz,
            Phase::Aggregate => &self.aggregate,
        }
    }

    /// The values of docs/model.md §3 (seed §4.1), for the solver's unit tests; a run takes
    /// its materials from the preset (whose schema holds the only defaults).
    #[cfg(test)]
    pub(crate) fn paper() -> Self {
        Materials {
            mortar: PhaseMaterial {
                youngs_modulus_pa: 28e9,
                poisson_ratio: 0.2,
                tensile_strength_pa: Some(2e6),
                shrinkage_ratio: 1.0,
                diffusivity_ratio: 1.0,
                density_kg_m3: 2200.0,
                fracture_energy_n_per_m: 40.0,
            },
            itz: PhaseMaterial {
                youngs_modulus_pa: 24e9,
                poisson_ratio: 0.2,
                tensile_strength_pa: Some(1e6),
                shrinkage_ratio: 1.0,
                diffusivity_ratio: 2.0,
                density_kg_m3: 2100.0,
                fracture_energy_n_per_m: 20.0,
            },
            aggregate: PhaseMaterial {
                youngs_modulus_pa: 72e9,
                poisson_ratio: 0.2,
                tensile_strength_pa: None,
                shrinkage_ratio: 0.0,
                diffusivity_ratio: 0.01,
                density_kg_m3: 2650.0,
                fracture_energy_n_per_m: 0.0,
            },
        }
    }
}
