//! The seed's SPH solid (seed eqs. 5–6, 17–19) brought to rest by damped dynamic relaxation
//! (docs/model.md §6).
//!
//! Each iteration is one explicit step in fictitious time: the velocity gradient (plain SPH
//! gradient, as the seed writes it) updates the density by continuity (p = K (ρ/ρ0 − 1)) and
//! the deviatoric stress by Hooke's law in Jaumann-rate form; the momentum equation in the
//! symmetric σ_i/ρ_i² + σ_j/ρ_j² form with Monaghan's artificial viscosity Π_ij and the
//! Gray–Monaghan artificial stress (R_i + R_j) f_ijⁿ gives the force, to which the hourglass
//! penalty of the total-Lagrangian operator is added (without it the plain SPH gradient leaves
//! zero-energy modes that take ~10⁵ iterations to settle). Forces use the physical masses and
//! densities, so the equilibrium does not depend on the mass scaling; the inertia is
//! fictitious (equal wave speed everywhere, Courant number 0.3) and the viscous damping is kept
//! near critical for the lowest mode by the Rayleigh-quotient estimate of its frequency
//! (Underwood's adaptive dynamic relaxation).
//!
//! The artificial stress exists against the tensile instability of particles moving through
//! each other's kernels; with the reference configuration fixed (small strain) that mechanism
//! is absent, and the term only shifts the equilibrium slightly. It is kept, as the seed has it.

use rayon::prelude::*;

use super::{EquilibriumSolver, MechanicsOptions, Model, SolveReport, Terms};
use crate::solver::kernel::SINGULARITY_REGULARISER;
use crate::solver::linalg::CHUNK;

/// Dynamic-relaxation state carried between solves (the warm start).
struct DrState {
    /// Velocity in fictitious time (m per step).
    v: Vec<[f64; 2]>,
    /// Physical density, evolved by the continuity equation.
    rho: Vec<f64>,
    /// Deviatoric stress [xx, yy, xy, zz] (Pa), evolved by Hooke's law in rate form.
    tau: Vec<[f64; 4]>,
    /// Fictitious density per particle: equal wave speed C·h per step everywhere.
    rho_fictitious: Vec<f64>,
}

impl DrState {
    /// Failed particles carry nothing: their state restarts from rest.
    fn on_failure(&mut self, failed: &[usize], density: &[f64]) {
        for &i in failed {
            self.v[i] = [0.0; 2];
            self.tau[i] = [0.0; 4];
            self.rho[i] = density[i];
        }
    }
}

/// Courant number of the dynamic relaxation (wave speed × step / h).
const DR_COURANT: f64 = 0.3;

/// Upper bound of the damping factor c: below 2, the velocity update stays a contraction even
/// when the Rayleigh-quotient estimate of the lowest frequency overshoots.
const MAX_DAMPING: f64 = 1.9;

/// The seed's SPH solid, relaxed to rest; it owns the fictitious motion between solves.
pub(super) struct DynamicRelaxation {
    options: MechanicsOptions,
    state: Option<DrState>,
}

impl DynamicRelaxation {
    pub(super) fn new(options: &MechanicsOptions) -> Self {
        DynamicRelaxation { options: *options, state: None }
    }
}

impl EquilibriumSolver for DynamicRelaxation {
    fn solve(
        &mut self,
        model: &Model,
        u: &mut [[f64; 2]],
        stress: &mut Vec<[f64; 3]>,
        max_iterations: usize,
    ) -> SolveReport {
        let dr = self.state.get_or_insert_with(|| DrState::at_rest(model));
        relax(model, &self.options, dr, u, stress, max_iterations)
    }

    fn on_failure(&mut self, model: &Model, failed: &[usize]) {
        if let Some(dr) = self.state.as_mut() {
            dr.on_failure(failed, &model.density);
        }
    }
}

impl DrState {
    /// At rest at the physical density, with the fictitious density that gives every particle
    /// the same wave speed C·h per step.
    fn at_rest(m: &Model) -> Self {
        let n = m.topo.n;
        let h = m.kernel.h();
        let rho_fictitious = (0..n)
            .map(|i| {
                let e = &m.mat.elastic[i];
                (e.bulk + 4.0 * e.mu / 3.0) / (DR_COURANT * h).powi(2)
            })
            .collect();
        DrState { v: vec![[0.0; 2]; n], rho: m.density.clone(), tau: vec![[0.0; 4]; n], rho_fictitious }
    }
}

/// Relaxes from the warm start (`u`, `dr`) for at most `max_iterations` steps; writes the
/// stress of the end state into `stress` (left as it was when there is no load).
fn relax(
    m: &Model,
    opts: &MechanicsOptions,
    dr: &mut DrState,
    u: &mut [[f64; 2]],
    stress: &mut Vec<[f64; 3]>,
    max_iterations: usize,
) -> SolveReport {
    let n = m.topo.n;
    let h = m.kernel.h();
    let volume = m.topo.volume;
    let w_ref = m.kernel.value(m.topo.dx);
    let c_fict = DR_COURANT * h;
    let active = |i: usize, j: usize| m.intact[i] && m.intact[j];

    // Physical force on every particle for the current state; with `shrinkage_only` the
    // force of σ_s alone at rest (the load scale of the residual).
    let force = |dr: &DrState, shrinkage_only: bool| -> (Vec<[f64; 2]>, Vec<[f64; 3]>) {
        let sigma: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| {
                if !m.intact[i] {
                    return [0.0; 3];
                }
                let s = m.mat.shrinkage_stress[i];
                if shrinkage_only {
                    return [s, s, 0.0];
                }
                let p = m.mat.elastic[i].bulk * (dr.rho[i] / m.density[i] - 1.0);
                let t = dr.tau[i];
                [-p + t[0] + s, -p + t[1] + s, t[2]]
            })
            .collect();
        // Artificial stress R_i = −ε σ'/ρ² on the tensile principal components.
        let artificial: Vec<[f64; 3]> = sigma
            .par_iter()
            .zip(dr.rho.par_iter())
            .map(|(s, rho)| {
                if opts.artificial_stress == 0.0 || shrinkage_only {
                    return [0.0; 3];
                }
                let (c, d) = (0.5 * (s[0] + s[1]), 0.5 * (s[0] - s[1]));
                let r = (d * d + s[2] * s[2]).sqrt();
                let (l1, l2) = (c + r, c - r);
                let theta = 0.5 * s[2].atan2(d);
                let (co, si) = (theta.cos(), theta.sin());
                let scale = -opts.artificial_stress / (rho * rho);
                let (r1, r2) = (if l1 > 0.0 { scale * l1 } else { 0.0 }, if l2 > 0.0 { scale * l2 } else { 0.0 });
                [r1 * co * co + r2 * si * si, r1 * si * si + r2 * co * co, (r1 - r2) * co * si]
            })
            .collect();
        let f: Vec<[f64; 2]> = (0..n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| {
                let mut acc = [0.0; 2];
                if !m.intact[i] {
                    return acc;
                }
                let (si, ri) = (sigma[i], dr.rho[i]);
                for p in m.topo.offsets[i]..m.topo.offsets[i + 1] {
                    let j = m.topo.nbrs[p] as usize;
                    if !active(i, j) {
                        continue;
                    }
                    let (sj, rj) = (sigma[j], dr.rho[j]);
                    let mj = rj * volume;
                    let a = |k: usize| si[k] / (ri * ri) + sj[k] / (rj * rj);
                    let mut coef = [a(0), a(1), a(2)];
                    if !shrinkage_only && opts.artificial_stress > 0.0 {
                        let fn_ = (m.topo.w[p] / w_ref).powi(opts.artificial_stress_exponent);
                        for k in 0..3 {
                            coef[k] += (artificial[i][k] + artificial[j][k]) * fn_;
                        }
                    }
                    let g = m.topo.grad_raw[p];
                    // grad_raw holds V_j ∇W; the seed's sum has m_j ∇W.
                    let (gx, gy) = (g[0] / volume, g[1] / volume);
                    acc[0] += mj * (coef[0] * gx + coef[2] * gy);
                    acc[1] += mj * (coef[2] * gx + coef[1] * gy);
                }
                let mi = ri * volume;
                [mi * acc[0], mi * acc[1]]
            })
            .collect();
        (f, sigma)
    };

    let (load, _) = force(dr, true);
    let load_norm = load.iter().map(|f| f[0] * f[0] + f[1] * f[1]).sum::<f64>().sqrt();
    let mut report = SolveReport::default();
    if load_norm == 0.0 {
        report.converged = true;
        return report;
    }
    let tolerance = opts.tolerance * load_norm;
    let mut damping = 0.0f64;

    let mut previous_force: Option<Vec<[f64; 2]>> = None;
    let mut last_du: Vec<[f64; 2]> = vec![[0.0; 2]; n];
    loop {
        let (f, sigma) = force(dr, false);
        // Hourglass control (docs/model.md §6): the plain SPH gradient leaves zero-energy modes
        // that would never settle; the same penalty as the total-Lagrangian solver's.
        let mut f = f;
        if opts.hourglass > 0.0 {
            let mut hg = vec![[0.0; 2]; n];
            m.tl.apply(&m.topo, &m.mat, u, Terms::HourglassOnly, &mut hg);
            for (fi, hi) in f.iter_mut().zip(&hg) {
                fi[0] -= hi[0];
                fi[1] -= hi[1];
            }
        }
        let residual = f.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>().sqrt();
        report.relative_residual = residual / load_norm;
        report.kinetic_energy =
            (0..n).map(|i| 0.5 * dr.rho_fictitious[i] * volume * (dr.v[i][0].powi(2) + dr.v[i][1].powi(2))).sum();
        if residual <= tolerance || !residual.is_finite() {
            report.converged = residual.is_finite();
            *stress = sigma;
            break;
        }
        if report.iterations >= max_iterations {
            *stress = sigma;
            break;
        }

        // Underwood: ω² ≈ Δuᵀ K Δu / Δuᵀ M Δu with K Δu ≈ −ΔF.
        if let Some(prev) = &previous_force {
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                let du = last_du[i];
                num -= du[0] * (f[i][0] - prev[i][0]) + du[1] * (f[i][1] - prev[i][1]);
                den += dr.rho_fictitious[i] * volume * (du[0] * du[0] + du[1] * du[1]);
            }
            if den > 0.0 && num > 0.0 {
                damping = (2.0 * (num / den).sqrt()).min(MAX_DAMPING);
            }
        }
        // Velocity update with viscous damping c (step 1), plus artificial viscosity of
        // the fictitious motion.
        let rho_f = &dr.rho_fictitious;
        let v_old = dr.v.clone();
        let visc: Vec<[f64; 2]> = (0..n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| {
                let mut acc = [0.0; 2];
                if opts.viscosity_alpha == 0.0 && opts.viscosity_beta == 0.0 || !m.intact[i] {
                    return acc;
                }
                for p in m.topo.offsets[i]..m.topo.offsets[i + 1] {
                    let j = m.topo.nbrs[p] as usize;
                    if !active(i, j) {
                        continue;
                    }
                    let x = [-m.topo.sep[p][0], -m.topo.sep[p][1]]; // x_i − x_j
                    let vij = [v_old[i][0] - v_old[j][0], v_old[i][1] - v_old[j][1]];
                    let vx = vij[0] * x[0] + vij[1] * x[1];
                    if vx >= 0.0 {
                        continue;
                    }
                    let r2 = x[0] * x[0] + x[1] * x[1];
                    let mu = h * vx / (r2 + SINGULARITY_REGULARISER * h * h);
                    let rho_bar = 0.5 * (rho_f[i] + rho_f[j]);
                    let pi = (-opts.viscosity_alpha * c_fict * mu + opts.viscosity_beta * mu * mu) / rho_bar;
                    let g = m.topo.grad_raw[p];
                    let mj = rho_f[j] * volume;
                    acc[0] -= mj * pi * g[0] / volume;
                    acc[1] -= mj * pi * g[1] / volume;
                }
                acc
            })
            .collect();
        for i in 0..n {
            if !m.intact[i] {
                dr.v[i] = [0.0; 2];
                last_du[i] = [0.0; 2];
                continue;
            }
            let m_f = rho_f[i] * volume;
            for k in 0..2 {
                let a = f[i][k] / m_f + visc[i][k];
                dr.v[i][k] = ((2.0 - damping) * dr.v[i][k] + 2.0 * a) / (2.0 + damping);
                last_du[i][k] = dr.v[i][k];
                u[i][k] += dr.v[i][k];
            }
        }
        // Continuity and Hooke's law in rate form, from the plain SPH velocity gradient.
        let updates: Vec<(f64, [f64; 4])> = (0..n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| {
                if !m.intact[i] {
                    return (m.density[i], [0.0; 4]);
                }
                let mut gv = [0.0; 4];
                let vi = dr.v[i];
                for p in m.topo.offsets[i]..m.topo.offsets[i + 1] {
                    let j = m.topo.nbrs[p] as usize;
                    if !active(i, j) {
                        continue;
                    }
                    let g = m.topo.grad_raw[p];
                    let d = [dr.v[j][0] - vi[0], dr.v[j][1] - vi[1]];
                    gv[0] += d[0] * g[0];
                    gv[1] += d[0] * g[1];
                    gv[2] += d[1] * g[0];
                    gv[3] += d[1] * g[1];
                }
                let div = gv[0] + gv[3];
                let rho = dr.rho[i] * (1.0 - div);
                let mu = m.mat.elastic[i].mu;
                let (exx, eyy, exy) = (gv[0], gv[3], 0.5 * (gv[1] + gv[2]));
                let w = 0.5 * (gv[1] - gv[2]); // spin ω_xy
                let t = dr.tau[i];
                let third = div / 3.0;
                // Jaumann terms τω^T + ωτ in 2D: xx: 2 τxy ω, yy: −2 τxy ω, xy: (τyy − τxx) ω.
                let tau = [
                    t[0] + 2.0 * mu * (exx - third) + 2.0 * t[2] * w,
                    t[1] + 2.0 * mu * (eyy - third) - 2.0 * t[2] * w,
                    t[2] + 2.0 * mu * exy + (t[1] - t[0]) * w,
                    t[3] + 2.0 * mu * (-third),
                ];
                (rho, tau)
            })
            .collect();
        for (i, (rho, tau)) in updates.into_iter().enumerate() {
            dr.rho[i] = rho;
            dr.tau[i] = tau;
        }
        previous_force = Some(f);
        report.iterations += 1;
    }
    m.remove_rigid_motion(u);
    report
}
