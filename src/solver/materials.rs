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

impl PhaseMaterial {
    /// This material filling `share` of a cell whose rest is void (a cell a sliding core's
    /// surface cuts, docs/model.md §7.5): the stiffness, and with it the shrinkage stress, in
    /// proportion.
    pub fn with_share(&self, share: f64) -> PhaseMaterial {
        PhaseMaterial { youngs_modulus_pa: share * self.youngs_modulus_pa, ..*self }
    }

    /// A particle whose cell `phase` fills to `share` and the mortar the rest (docs/model.md
    /// §2): stiffness and diffusivity the Hill average (the mean of the parallel and the series
    /// mixture, for a layer that is loaded both along and across), density and shrinkage the
    /// volume average, strength and fracture energy `phase`'s: the ITZ's, since a crack through
    /// the layer runs in its weakest part; an inclusion's (it never fails) for a cell its
    /// surface cuts, since the crack runs in the whole mortar cells beyond it. Share 1 is
    /// `phase`, 0 the mortar, exactly.
    pub fn blend(phase: &PhaseMaterial, mortar: &PhaseMaterial, share: f64) -> PhaseMaterial {
        if share >= 1.0 {
            return *phase;
        }
        if share <= 0.0 {
            return *mortar;
        }
        let linear = |a: f64, b: f64| share * a + (1.0 - share) * b;
        let hill = |a: f64, b: f64| 0.5 * (linear(a, b) + 1.0 / (share / a + (1.0 - share) / b));
        PhaseMaterial {
            youngs_modulus_pa: hill(phase.youngs_modulus_pa, mortar.youngs_modulus_pa),
            poisson_ratio: linear(phase.poisson_ratio, mortar.poisson_ratio),
            tensile_strength_pa: phase.tensile_strength_pa,
            shrinkage_ratio: linear(phase.shrinkage_ratio, mortar.shrinkage_ratio),
            diffusivity_ratio: hill(phase.diffusivity_ratio, mortar.diffusivity_ratio),
            density_kg_m3: linear(phase.density_kg_m3, mortar.density_kg_m3),
            fracture_energy_n_per_m: phase.fracture_energy_n_per_m,
        }
    }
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

    /// Each particle's material: its phase's blended with the mortar's by the share of its
    /// cell that its phase fills (`PhaseMap::share`, docs/model.md §2).
    pub fn of_particles(&self, phases: &[Phase], share: &[f64]) -> Vec<PhaseMaterial> {
        phases.iter().zip(share).map(|(&p, &share)| PhaseMaterial::blend(self.of(p), &self.mortar, share)).collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blend_lies_between_its_phases_and_ends_at_them() {
        let m = Materials::paper();
        assert_eq!(PhaseMaterial::blend(&m.itz, &m.mortar, 1.0), m.itz);
        assert_eq!(PhaseMaterial::blend(&m.itz, &m.mortar, 0.0), m.mortar);
        let half = PhaseMaterial::blend(&m.itz, &m.mortar, 0.5);
        // Hill: the mean of 26 GPa (parallel) and 1/(0.5/24 + 0.5/28) = 25.846 GPa (series).
        assert!((half.youngs_modulus_pa - 0.5 * (26e9 + 1.0 / (0.5 / 24e9 + 0.5 / 28e9))).abs() < 1.0);
        assert!(half.diffusivity_ratio > 1.0 && half.diffusivity_ratio < 1.5, "{}", half.diffusivity_ratio);
        assert_eq!(half.tensile_strength_pa, m.itz.tensile_strength_pa);
        assert_eq!(half.fracture_energy_n_per_m, m.itz.fracture_energy_n_per_m);
    }
}
