//! The material's history (docs/model.md §5.2–5.3): ageing stiffness in rate form and creep by
//! the exponential algorithm, so that each step stays one symmetric positive definite solve.
//!
//! Over a step the stress grows by Δσ̃ = E'' D (Δε + Δε_s I − Δε''), with D the isotropic stiffness
//! of unit modulus (the particle's ν), E'' the step's incremental modulus and Δε'' what the creep
//! history adds whatever the step's stress does. Written as σ̃ = C'' ε + σ̃*, the history is the
//! eigenstress σ̃* = σ̃_n − C'' ε_n + C'' (Δε_s I − Δε''), and the operator is plane strain's with
//! moduli C'' and this eigenstress. Stresses here are effective (undamaged): a particle of
//! secant stiffness s carries s σ̃. Components are [xx, yy, xy, zz], strains tensorial.

use super::Elastic;
use crate::solver::creep::ChainStep;

/// [xx, yy, xy, zz] of a stress or strain.
pub(super) type Tensor = [f64; 4];

/// C ε for Lamé constants (λ, μ): λ tr ε I + 2 μ ε.
pub(super) fn stiffness_times(e: &Elastic, eps: Tensor) -> Tensor {
    let tr = eps[0] + eps[1] + eps[3];
    [
        e.lambda * tr + 2.0 * e.mu * eps[0],
        e.lambda * tr + 2.0 * e.mu * eps[1],
        2.0 * e.mu * eps[2],
        e.lambda * tr + 2.0 * e.mu * eps[3],
    ]
}

/// D⁻¹ σ for unit modulus and Poisson's ratio ν: (1 + ν) σ − ν tr σ I.
fn unit_compliance_times(nu: f64, s: Tensor) -> Tensor {
    let tr = s[0] + s[1] + s[3];
    [(1.0 + nu) * s[0] - nu * tr, (1.0 + nu) * s[1] - nu * tr, (1.0 + nu) * s[2], (1.0 + nu) * s[3] - nu * tr]
}

/// The per-particle state the history needs, for every real particle.
pub(super) struct History {
    /// σ̃_n: the effective stress at the end of the last step.
    pub(super) stress: Vec<Tensor>,
    /// ε_n: the strain the operator saw at the end of the last step (its kernel gradient and ε_zz).
    pub(super) strain: Vec<Tensor>,
    /// ε_s at the end of the last step.
    pub(super) shrinkage: Vec<f64>,
    /// The chain's unit strains γ_μ, `units` tensors per particle (none without creep).
    units: usize,
    chain: Vec<Tensor>,
    /// Δε'' of the present step.
    pub(super) creep_increment: Vec<Tensor>,
    /// The present step's chain coefficients.
    step: Option<ChainStep>,
}

impl History {
    /// A history at rest: no stress, strain or shrinkage yet.
    pub(super) fn new(n: usize, units: usize) -> Self {
        History {
            stress: vec![[0.0; 4]; n],
            strain: vec![[0.0; 4]; n],
            shrinkage: vec![0.0; n],
            units,
            chain: vec![[0.0; 4]; n * units],
            creep_increment: vec![[0.0; 4]; n],
            step: None,
        }
    }

    /// Starts a step with the chain's coefficients (`None`: no creep): Δε'' = Σ_μ (1 − β_μ)
    /// (c_μ D⁻¹ σ̃_n / E₂₈ − γ_μ) for the particles that creep (`creeps`), with ν and E₂₈ each
    /// particle's.
    pub(super) fn begin(&mut self, step: Option<ChainStep>, creeps: &[bool], base: &[Elastic]) {
        if let Some(s) = &step {
            debug_assert_eq!(s.decay.len(), self.units);
            for i in 0..self.stress.len() {
                let mut inc = [0.0; 4];
                if creeps[i] {
                    let (e28, nu) = super::axial::youngs_and_poisson(&base[i]);
                    let unit = unit_compliance_times(nu, self.stress[i]);
                    for m in 0..self.units {
                        let g = self.chain[i * self.units + m];
                        let w = 1.0 - s.decay[m];
                        for k in 0..4 {
                            inc[k] += w * (s.compliance[m] * unit[k] / e28 - g[k]);
                        }
                    }
                }
                self.creep_increment[i] = inc;
            }
        }
        self.step = step;
    }

    /// The largest component of the present step's creep increment Δε''.
    pub(super) fn largest_creep_increment(&self) -> f64 {
        self.creep_increment.iter().flat_map(|d| d.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The effective eigenstress σ̃* of particle i for the present shrinkage `shrinkage` and the
    /// step's moduli `now` (undamaged).
    pub(super) fn eigenstress(&self, i: usize, now: &Elastic, shrinkage: f64) -> Tensor {
        let ds = shrinkage - self.shrinkage[i];
        let d = self.creep_increment[i];
        let e = self.strain[i];
        // σ̃_n − C''(ε_n − Δε_s I + Δε'').
        let c = stiffness_times(now, [e[0] - ds + d[0], e[1] - ds + d[1], e[2] + d[2], e[3] - ds + d[3]]);
        let s = self.stress[i];
        [s[0] - c[0], s[1] - c[1], s[2] - c[2], s[3] - c[3]]
    }

    /// Ends the step of particle i at the strain `strain` it reached, under the step's moduli
    /// `now` and eigenstress `eigen`: the new effective stress, and, where it creeps (`creep`: its
    /// 28-day constants), the chain's units take their share of the step,
    /// γ_μ += (1 − β_μ)(c_μ D⁻¹ σ̃_n/E₂₈ − γ_μ) + (1 − λ_μ) c_μ D⁻¹ Δσ̃/E₂₈.
    pub(super) fn commit(
        &mut self,
        i: usize,
        strain: Tensor,
        now: &Elastic,
        eigen: Tensor,
        shrinkage: f64,
        creep: Option<&Elastic>,
    ) {
        let c = stiffness_times(now, strain);
        let next = [c[0] + eigen[0], c[1] + eigen[1], c[2] + eigen[2], c[3] + eigen[3]];
        if let (Some(s), Some(base)) = (&self.step, creep) {
            let (e28, nu) = super::axial::youngs_and_poisson(base);
            let before = unit_compliance_times(nu, self.stress[i]);
            let delta = unit_compliance_times(
                nu,
                [
                    next[0] - self.stress[i][0],
                    next[1] - self.stress[i][1],
                    next[2] - self.stress[i][2],
                    next[3] - self.stress[i][3],
                ],
            );
            for m in 0..self.units {
                let g = &mut self.chain[i * self.units + m];
                let w = 1.0 - s.decay[m];
                for k in 0..4 {
                    g[k] += w * (s.compliance[m] * before[k] / e28 - g[k]) + s.instant[m] * delta[k] / e28;
                }
            }
        }
        self.stress[i] = next;
        self.strain[i] = strain;
        self.shrinkage[i] = shrinkage;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::creep::{BasicCreep, KelvinChain};

    /// Issue 15: a material point under a uniaxial stress held from t₀ = 7 days (applied over
    /// the first 1 s step) creeps as the chain's compliance function J(t, t₀) — computed by
    /// quadrature of the chain's definition, not by the algorithm — within 1 % from a quarter
    /// hour on, with steps growing 20 % each to a day (measured: below 0.1 %); and the stress
    /// the history carries stays the one applied.
    #[test]
    fn a_held_stress_creeps_as_the_chains_compliance() {
        let chain =
            KelvinChain::fit(BasicCreep { fcm_mpa: 38.0 }, 7.0, &[0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]).unwrap();
        let (e28, nu) = (25e9, 0.2);
        let base = Elastic::new(e28, nu);
        let mut h = History::new(1, chain.retardation_days.len());
        let sigma = 1e6;
        let (mut t, mut dt) = (0.0f64, 1.0 / 86_400.0);
        let mut strain = [0.0; 4];
        let mut worst = 0.0f64;
        while t < 28.0 {
            let step = chain.step(7.0 + t, dt);
            let factor = 1.0 / (1.0 + step.instant.iter().sum::<f64>());
            let now = Elastic::new(factor * e28, nu);
            h.begin(Some(step), &[true], &[base]);
            let target = [sigma, 0.0, 0.0, 0.0];
            let ds: Tensor = std::array::from_fn(|k| target[k] - h.stress[0][k]);
            let unit = unit_compliance_times(nu, ds);
            for k in 0..4 {
                strain[k] += unit[k] / (factor * e28) + h.creep_increment[0][k];
            }
            let eigen = h.eigenstress(0, &now, 0.0);
            h.commit(0, strain, &now, eigen, 0.0, Some(&base));
            t += dt;
            for k in 0..4 {
                assert!((h.stress[0][k] - target[k]).abs() < 1e-6 * sigma, "day {t}: {:?}", h.stress[0]);
            }
            if t >= 0.01 {
                let exact = sigma / e28 * (1.0 + chain.creep_compliance(7.0 + t, 7.0));
                worst = worst.max((strain[0] / exact - 1.0).abs());
            }
            dt = (1.2 * dt).min(1.0);
        }
        println!("worst {:.3} % of J(t, t₀)σ; at 28 days J·E₂₈ = {:.3}", 100.0 * worst, strain[0] * e28 / sigma);
        assert!(worst < 0.01, "{worst}");
    }
}
