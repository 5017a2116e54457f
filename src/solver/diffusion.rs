//! Humidity diffusion ∂h/∂t = ∇·(D ∇h) (seed §3.2 eqs. 10–14; docs/model.md §4).
//!
//! Two SPH operators:
//! - **two-step** (the seed's): a flux q_i = D_i Σ_j V_j (h_j − h_i) ∇_i W_ij, then
//!   dh_i/dt = Σ_j V_j (q_j − q_i)·∇_i W_ij (seed eqs. 13–14);
//! - **single-pass** (Brookshaw / Cleary–Monaghan): dh_i/dt = Σ_j V_j 2 D̄_ij (h_i − h_j)
//!   (r_ij·∇_i W_ij)/(r_ij² + η²), η² = 0.01 h² ([`SINGULARITY_REGULARISER`]), with the harmonic mean D̄_ij = 2 D_i D_j / (D_i + D_j).
//!
//! On the free (unknown) particles both read dh/dt = b − A h with A symmetric positive
//! semi-definite and b the pull of the held boundary particles. That shared form gives the
//! explicit step, the implicit θ-scheme (backward Euler, Crank–Nicolson) solved by conjugate
//! gradients, and the stability bound of the explicit step.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::geometry::ParticleSet;
use super::kernel::{Kernel, SINGULARITY_REGULARISER};
use super::linalg::{self, CgReport, CHUNK};
use super::neighbours::NeighbourList;

/// The spatial operator (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiffusionOperator {
    SinglePass,
    TwoStep,
}

/// How the boundary humidity h_b on r = R is imposed (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryTreatment {
    /// A ring of lattice particles outside r = R, held at h_b.
    GhostRing,
    /// The ghost ring, with each real–ghost coupling scaled by 1/θ, θ the fraction of the pair
    /// distance that lies inside the disk, so that the linear profile between the pair reaches
    /// h_b exactly on r = R (a Shortley–Weller-type cut-cell correction; single-pass only).
    GhostWall,
    /// No ring; the outermost layer of real particles (r > R − dx) is held at h_b. The cruder
    /// option, kept so the accuracy study can show its cost.
    FixedSurface,
}

impl BoundaryTreatment {
    /// Thickness of the boundary ring the geometry must build for this treatment.
    pub fn ring_thickness(self, operator: DiffusionOperator, kernel_support: f64) -> f64 {
        match (self, operator) {
            (Self::FixedSurface, _) => 0.0,
            // The two-step operator needs the flux at ghosts within one support of a real
            // particle, and that flux needs a full support of its own.
            (_, DiffusionOperator::TwoStep) => 2.0 * kernel_support,
            (_, DiffusionOperator::SinglePass) => kernel_support,
        }
    }
}

/// Time integrator (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Backward Euler, unconditionally stable; with the single-pass operator it keeps the
    /// discrete maximum principle exactly.
    ImplicitEuler,
    /// Crank–Nicolson, second order, with the first steps taken by backward Euler to damp the
    /// initial jump (Rannacher start-up). Not monotone at large steps.
    CrankNicolson,
    /// Forward Euler, stable only below the bound `Diffusion::explicit_bound`.
    ExplicitEuler,
}

impl Integrator {
    pub fn is_implicit(self) -> bool {
        self != Self::ExplicitEuler
    }
}

/// Backward-Euler steps at the start of a Crank–Nicolson run.
pub const CRANK_NICOLSON_STARTUP_STEPS: usize = 2;

/// Smallest θ of the ghost-wall correction: caps the boost of a real particle that sits
/// (almost) on the surface at 1/θ_min.
pub const GHOST_WALL_MIN_FRACTION: f64 = 0.25;

/// The power iteration of the two-step operator's λ_max stops after this many iterations …
const POWER_ITERATIONS: usize = 200;
/// … or once λ changes by less than this fraction between iterations;
const POWER_ITERATION_TOLERANCE: f64 = 1e-4;
/// the explicit bound 2/λ_max then uses λ_max enlarged by this margin (2 %), against the
/// estimate's approach from below.
const POWER_ITERATION_MARGIN: f64 = 1.02;

/// Numerical options of the diffusion stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffusionOptions {
    pub operator: DiffusionOperator,
    pub boundary: BoundaryTreatment,
    pub integrator: Integrator,
    /// The implicit solve stops at ‖r‖₂ ≤ this. Because M = I + θ dt A ≥ I, it also bounds
    /// the 2-norm (hence every entry) of the solution error.
    pub cg_tolerance: f64,
    pub cg_max_iterations: usize,
    /// Scale the operator so that it is exact for quadratic fields on the full lattice stencil
    /// (see [`lattice_correction`]).
    pub kernel_correction: bool,
}

/// Errors in setting up or stepping the diffusion.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DiffusionError {
    #[error("the {boundary:?} boundary is not defined for the {operator:?} operator (allowed: {allowed})")]
    UnsupportedBoundary { boundary: BoundaryTreatment, operator: DiffusionOperator, allowed: &'static str },
    #[error(
        "a step of {dt_s} s is above the explicit stability bound of {bound_s:.4} s \
         (dt ≤ {c:.3}·dx²/D_max with D_max = {d_max:.3e} m²/s); allowed: 0 < dt ≤ {bound_s:.4} s, \
         or an implicit integrator"
    )]
    ExplicitStepTooLarge { dt_s: f64, bound_s: f64, c: f64, d_max: f64 },
}

/// What one diffusion step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiffusionStepReport {
    pub dt: f64,
    pub cg: Option<CgReport>,
}

/// The assembled diffusion operator and its integrator state.
pub struct Diffusion {
    options: DiffusionOptions,
    /// Global particle index of each unknown.
    free: Vec<u32>,
    /// Global particle indices held at h_b.
    held: Vec<u32>,
    h_boundary: f64,
    n_total: usize,
    /// diag(A) per unknown.
    diag: Vec<f64>,
    /// b per unknown: the constant pull of the held particles.
    source: Vec<f64>,
    form: Form,
    /// Largest diffusivity (m²/s) and the lattice spacing, for messages.
    d_max: f64,
    dx: f64,
    /// Last increment u^n − u^{n−1} and its dt, for the warm start of the implicit solve.
    last_increment: Vec<f64>,
    last_dt: f64,
    steps_taken: usize,
    explicit_bound: Option<f64>,
}

enum Form {
    /// Off-diagonal entries −c_ij of A in CSR over unknowns (c_ij > 0).
    SinglePass { offsets: Vec<usize>, cols: Vec<u32>, coef: Vec<f64> },
    /// Matrix-free: per directed pair (i, j) of the global list, V_j ∇_i W_ij.
    TwoStep { offsets: Vec<usize>, nbrs: Vec<u32>, grad: Vec<[f64; 2]>, diffusivity: Vec<f64> },
}

const NOT_FREE: u32 = u32::MAX;

/// One unknown's row of the single-pass operator as it is assembled.
struct SinglePassRow {
    /// Unknowns coupled to it, and the coupling c_ij > 0 of each.
    cols: Vec<u32>,
    coef: Vec<f64>,
    /// diag(A): the sum of all its couplings, held neighbours included.
    diag: f64,
    /// b: the pull of the held neighbours, Σ c_ij h_b.
    source: f64,
}

impl Diffusion {
    /// Assembles the operator. `diffusivity` is D (m²/s) of every particle, boundary ones
    /// included; `neighbours` must use the kernel's support as cut-off.
    pub fn new(
        particles: &ParticleSet,
        neighbours: &NeighbourList,
        kernel: &Kernel,
        diffusivity: &[f64],
        h_boundary: f64,
        options: DiffusionOptions,
    ) -> Result<Self, DiffusionError> {
        let n_total = particles.len();
        let op = options.operator;
        let unsupported =
            |allowed| DiffusionError::UnsupportedBoundary { boundary: options.boundary, operator: op, allowed };
        match (op, options.boundary, options.integrator) {
            (DiffusionOperator::TwoStep, BoundaryTreatment::GhostWall, _) => {
                return Err(unsupported("the ghost ring or a fixed surface with the two-step operator"));
            }
            // Truncated supports make the two-step operator non-symmetric: CG does not apply.
            (DiffusionOperator::TwoStep, BoundaryTreatment::FixedSurface, i) if i.is_implicit() => {
                return Err(unsupported(
                    "the ghost ring with the two-step operator and an implicit integrator; a fixed surface only \
                     with explicit Euler",
                ));
            }
            _ => {}
        }

        let is_held = |i: usize| match options.boundary {
            BoundaryTreatment::FixedSurface => particles.radius_of(i) > particles.radius - particles.dx * (1.0 - 1e-9),
            _ => !particles.is_real(i),
        };
        let mut free = Vec::new();
        let mut held = Vec::new();
        let mut local = vec![NOT_FREE; n_total];
        for (i, slot) in local.iter_mut().enumerate() {
            if !particles.is_real(i) && options.boundary == BoundaryTreatment::FixedSurface {
                continue;
            }
            if is_held(i) {
                held.push(i as u32);
            } else {
                *slot = free.len() as u32;
                free.push(i as u32);
            }
        }
        let d_max = free.iter().map(|&i| diffusivity[i as usize]).fold(0.0, f64::max);
        let volume = particles.volume();
        let h = kernel.h();
        let n_free = free.len();
        let scale = if options.kernel_correction { lattice_correction(kernel, particles.dx, op) } else { 1.0 };

        let (form, diag, source) = match op {
            DiffusionOperator::SinglePass => {
                let rows: Vec<SinglePassRow> = free
                    .par_iter()
                    .map(|&gi| {
                        let i = gi as usize;
                        let (mut cols, mut coef) = (Vec::new(), Vec::new());
                        let (mut diag, mut source) = (0.0, 0.0);
                        for &gj in neighbours.of(i) {
                            let j = gj as usize;
                            let (rx, ry) = (particles.x[i] - particles.x[j], particles.y[i] - particles.y[j]);
                            let r2 = rx * rx + ry * ry;
                            let r = r2.sqrt();
                            // Boundary pairs conduct with the particle's own D.
                            let (di, dj) =
                                (diffusivity[i], if local[j] == NOT_FREE { diffusivity[i] } else { diffusivity[j] });
                            let d_pair = if di + dj > 0.0 { 2.0 * di * dj / (di + dj) } else { 0.0 };
                            // −r·∇W = −r W'(r) ≥ 0.
                            let mut c = scale * volume * 2.0 * d_pair * (-r * kernel.derivative(r))
                                / (r2 + SINGULARITY_REGULARISER * h * h);
                            if c == 0.0 {
                                continue;
                            }
                            if local[j] == NOT_FREE {
                                if options.boundary == BoundaryTreatment::GhostWall {
                                    c /= wall_fraction(particles, i, j).max(GHOST_WALL_MIN_FRACTION);
                                }
                                source += c * h_boundary;
                            } else {
                                cols.push(local[j]);
                                coef.push(c);
                            }
                            diag += c;
                        }
                        SinglePassRow { cols, coef, diag, source }
                    })
                    .collect();
                let mut offsets = Vec::with_capacity(n_free + 1);
                offsets.push(0);
                let (mut cols, mut coef) = (Vec::new(), Vec::new());
                let mut diag = Vec::with_capacity(n_free);
                let mut source = Vec::with_capacity(n_free);
                for row in rows {
                    cols.extend(row.cols);
                    coef.extend(row.coef);
                    offsets.push(cols.len());
                    diag.push(row.diag);
                    source.push(row.source);
                }
                (Form::SinglePass { offsets, cols, coef }, diag, source)
            }
            DiffusionOperator::TwoStep => {
                let grad: Vec<[f64; 2]> = (0..n_total)
                    .into_par_iter()
                    .flat_map_iter(|i| {
                        neighbours.of(i).iter().map(move |&gj| {
                            let j = gj as usize;
                            let (gx, gy) =
                                kernel.gradient(particles.x[i] - particles.x[j], particles.y[i] - particles.y[j]);
                            [scale * volume * gx, scale * volume * gy]
                        })
                    })
                    .collect();
                let form = Form::TwoStep {
                    offsets: neighbours.offsets.clone(),
                    nbrs: neighbours.indices.clone(),
                    grad,
                    diffusivity: diffusivity.to_vec(),
                };
                // diag(A)_k = Σ_i D_i |G_ik|² over the rows i whose gradient involves k, plus
                // D_k |G_kk|² (zero for a full, symmetric support).
                let Form::TwoStep { offsets, nbrs, grad, diffusivity: dv, .. } = &form else { unreachable!() };
                let diag: Vec<f64> = free
                    .par_iter()
                    .map(|&gk| {
                        let k = gk as usize;
                        let mut self_grad = [0.0; 2];
                        let mut sum = 0.0;
                        for p in offsets[k]..offsets[k + 1] {
                            let g = grad[p];
                            // G_ik = V ∇_i W_ik = −V ∇_k W_ki for the symmetric kernel.
                            sum += dv[nbrs[p] as usize] * (g[0] * g[0] + g[1] * g[1]);
                            self_grad[0] -= g[0];
                            self_grad[1] -= g[1];
                        }
                        sum + dv[k] * (self_grad[0] * self_grad[0] + self_grad[1] * self_grad[1])
                    })
                    .collect();
                (form, diag, Vec::new())
            }
        };

        let mut diffusion = Diffusion {
            options,
            free,
            held,
            h_boundary,
            n_total,
            diag,
            source,
            form,
            d_max,
            dx: particles.dx,
            last_increment: vec![0.0; n_free],
            last_dt: 0.0,
            steps_taken: 0,
            explicit_bound: None,
        };
        if op == DiffusionOperator::TwoStep {
            // b = L(h) with the unknowns at zero and the held particles at h_b.
            let mut full = vec![0.0; n_total];
            for &g in &diffusion.held {
                full[g as usize] = h_boundary;
            }
            let mut b = vec![0.0; n_free];
            diffusion.two_step_rate(&full, &mut b);
            diffusion.source = b;
        }
        Ok(diffusion)
    }

    pub fn options(&self) -> DiffusionOptions {
        self.options
    }

    /// Number of unknowns.
    pub fn unknowns(&self) -> usize {
        self.free.len()
    }

    /// Global indices of the particles held at h_b.
    pub fn held(&self) -> &[u32] {
        &self.held
    }

    /// out = A x on unknowns.
    fn apply_a(&self, x: &[f64], out: &mut [f64]) {
        match &self.form {
            Form::SinglePass { offsets, cols, coef } => {
                out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
                    let start = c * CHUNK;
                    for (k, o) in chunk.iter_mut().enumerate() {
                        let i = start + k;
                        let mut s = self.diag[i] * x[i];
                        for p in offsets[i]..offsets[i + 1] {
                            s -= coef[p] * x[cols[p] as usize];
                        }
                        *o = s;
                    }
                });
            }
            Form::TwoStep { .. } => {
                let mut full = vec![0.0; self.n_total];
                for (k, &g) in self.free.iter().enumerate() {
                    full[g as usize] = x[k];
                }
                self.two_step_rate(&full, out);
                out.par_iter_mut().for_each(|v| *v = -*v);
            }
        }
    }

    /// The seed's two-step rate on unknowns from a full humidity vector (eqs. 13–14).
    fn two_step_rate(&self, full: &[f64], out: &mut [f64]) {
        let Form::TwoStep { offsets, nbrs, grad, diffusivity, .. } = &self.form else { unreachable!() };
        // Flux q_i = D_i Σ_j V_j (h_j − h_i) ∇_i W_ij at every particle (eq. 13).
        let flux: Vec<[f64; 2]> = (0..self.n_total)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| {
                let mut q = [0.0; 2];
                for p in offsets[i]..offsets[i + 1] {
                    let dh = full[nbrs[p] as usize] - full[i];
                    q[0] += dh * grad[p][0];
                    q[1] += dh * grad[p][1];
                }
                [diffusivity[i] * q[0], diffusivity[i] * q[1]]
            })
            .collect();
        // dh_i/dt = Σ_j V_j (q_j − q_i)·∇_i W_ij (eq. 14).
        out.par_iter_mut().with_min_len(CHUNK).enumerate().for_each(|(k, o)| {
            let i = self.free[k] as usize;
            let mut s = 0.0;
            for p in offsets[i]..offsets[i + 1] {
                let qj = flux[nbrs[p] as usize];
                s += (qj[0] - flux[i][0]) * grad[p][0] + (qj[1] - flux[i][1]) * grad[p][1];
            }
            *o = s;
        });
    }

    /// The largest explicit step (s): for the single-pass operator 1/max diag(A), which keeps
    /// every update a convex combination (maximum principle, hence also stability); for the
    /// two-step operator 2/λ_max(A), λ_max by power iteration with a 2 % margin.
    pub fn explicit_bound(&mut self) -> f64 {
        if let Some(b) = self.explicit_bound {
            return b;
        }
        let bound = match self.options.operator {
            DiffusionOperator::SinglePass => 1.0 / self.diag.iter().cloned().fold(0.0, f64::max),
            DiffusionOperator::TwoStep => 2.0 / (POWER_ITERATION_MARGIN * self.largest_eigenvalue()),
        };
        self.explicit_bound = Some(bound);
        bound
    }

    /// The bound as the constant C of dt ≤ C·dx²/D_max.
    pub fn explicit_bound_constant(&mut self) -> f64 {
        self.explicit_bound() * self.d_max / (self.dx * self.dx)
    }

    fn largest_eigenvalue(&self) -> f64 {
        let n = self.unknowns();
        // Start from a checkerboard-like vector: rich in the high-frequency modes.
        let mut v: Vec<f64> =
            (0..n).map(|k| if (self.free[k] as usize * 7919).is_multiple_of(3) { 1.0 } else { -0.7 }).collect();
        let mut av = vec![0.0; n];
        let mut lambda = 0.0;
        for _ in 0..POWER_ITERATIONS {
            let norm = linalg::dot(&v, &v).sqrt();
            v.iter_mut().for_each(|x| *x /= norm);
            self.apply_a(&v, &mut av);
            let next = linalg::dot(&v, &av);
            let converged = (next - lambda).abs() <= POWER_ITERATION_TOLERANCE * next.abs();
            lambda = next;
            std::mem::swap(&mut v, &mut av);
            if converged {
                break;
            }
        }
        lambda
    }

    /// Checks a fixed explicit step against the bound.
    pub fn check_explicit_step(&mut self, dt: f64) -> Result<(), DiffusionError> {
        let bound = self.explicit_bound();
        if dt > bound {
            return Err(DiffusionError::ExplicitStepTooLarge {
                dt_s: dt,
                bound_s: bound,
                c: self.explicit_bound_constant(),
                d_max: self.d_max,
            });
        }
        Ok(())
    }

    /// Advances the humidity of all particles (`humidity`, global indexing) by `dt` seconds.
    pub fn step(&mut self, humidity: &mut [f64], dt: f64) -> Result<DiffusionStepReport, DiffusionError> {
        let n = self.unknowns();
        let u: Vec<f64> = self.free.iter().map(|&g| humidity[g as usize]).collect();
        let mut next = u.clone();
        let mut report = DiffusionStepReport { dt, cg: None };
        let theta = match self.options.integrator {
            Integrator::ExplicitEuler => None,
            Integrator::ImplicitEuler => Some(1.0),
            Integrator::CrankNicolson if self.steps_taken < CRANK_NICOLSON_STARTUP_STEPS => Some(1.0),
            Integrator::CrankNicolson => Some(0.5),
        };
        let mut au = vec![0.0; n];
        match theta {
            None => {
                self.check_explicit_step(dt)?;
                self.apply_a(&u, &mut au);
                next.par_iter_mut()
                    .zip(au.par_iter())
                    .zip(self.source.par_iter())
                    .for_each(|((x, a), b)| *x += dt * (b - a));
            }
            Some(theta) => {
                // (I + θ dt A) u⁺ = u + dt b − (1 − θ) dt A u
                if theta < 1.0 {
                    self.apply_a(&u, &mut au);
                }
                let rhs: Vec<f64> = (0..n)
                    .into_par_iter()
                    .with_min_len(CHUNK)
                    .map(|k| u[k] + dt * self.source[k] - (1.0 - theta) * dt * au[k])
                    .collect();
                let inv_diag: Vec<f64> = self.diag.par_iter().map(|d| 1.0 / (1.0 + theta * dt * d)).collect();
                if self.last_dt > 0.0 {
                    let scale = dt / self.last_dt;
                    next.par_iter_mut().zip(self.last_increment.par_iter()).for_each(|(x, inc)| *x += scale * inc);
                }
                let apply = |p: &[f64], out: &mut [f64]| {
                    self.apply_a(p, out);
                    out.par_iter_mut().zip(p.par_iter()).for_each(|(o, pi)| *o = pi + theta * dt * *o);
                };
                let cg = linalg::pcg(
                    apply,
                    &inv_diag,
                    &rhs,
                    &mut next,
                    self.options.cg_tolerance,
                    self.options.cg_max_iterations,
                );
                report.cg = Some(cg);
            }
        }
        self.last_increment
            .par_iter_mut()
            .zip(next.par_iter().zip(u.par_iter()))
            .for_each(|(inc, (a, b))| *inc = a - b);
        self.last_dt = dt;
        self.steps_taken += 1;
        for (k, &g) in self.free.iter().enumerate() {
            humidity[g as usize] = next[k];
        }
        for &g in &self.held {
            humidity[g as usize] = self.h_boundary;
        }
        Ok(report)
    }
}

/// The factor that makes the operator exact on the full lattice stencil.
///
/// SPH sums over a lattice are a quadrature of the kernel integrals, and at h = 1.3·dx the
/// quadrature is off by a few per cent: the single-pass Laplacian of |x|² comes out 3.7 % low
/// with Wendland C2 (the 0.01 h² regulariser adds 1.2 %), the gradient of x 2.6 % low. The
/// returned factor is, for the single-pass operator, 2d / Σ_j V_j r_ij² (−r_ij·∇W)/(r_ij² + 0.01h²)
/// (exact for quadratics, a renormalised Laplacian), and for the two-step operator the inverse
/// of the gradient moment Σ_j V_j x_ij ∂W/∂x (the Bonet–Lok correction matrix, a multiple of I
/// on the lattice), applied to both of its stages. Every real particle of a ghost-ring disk has
/// the full stencil, so one constant serves all; particles with truncated stencils
/// (`fixed_surface`) keep their truncation error.
pub fn lattice_correction(kernel: &Kernel, dx: f64, operator: DiffusionOperator) -> f64 {
    let reach = (kernel.support() / dx).ceil() as i64;
    let volume = dx * dx;
    let h = kernel.h();
    let mut moment = 0.0;
    for j in -reach..=reach {
        for i in -reach..=reach {
            let (x, y) = (i as f64 * dx, j as f64 * dx);
            let r2 = x * x + y * y;
            let r = r2.sqrt();
            if r == 0.0 || r >= kernel.support() {
                continue;
            }
            let dw = kernel.derivative(r);
            moment += match operator {
                DiffusionOperator::SinglePass => volume * r2 * (-r * dw) / (r2 + SINGULARITY_REGULARISER * h * h),
                DiffusionOperator::TwoStep => volume * x * (-x * dw / r),
            };
        }
    }
    match operator {
        // In 2D ∇²|x|² = 4 = 2 Σ V r² (−r W')/(r² + η²) · factor.
        DiffusionOperator::SinglePass => 2.0 / moment,
        DiffusionOperator::TwoStep => 1.0 / moment,
    }
}

/// Fraction θ ∈ [0, 1] of the segment from real particle i to boundary particle j that lies
/// inside the disk r ≤ R.
fn wall_fraction(p: &ParticleSet, i: usize, j: usize) -> f64 {
    let (px, py) = (p.x[i], p.y[i]);
    let (dx, dy) = (p.x[j] - px, p.y[j] - py);
    let a = dx * dx + dy * dy;
    let b = px * dx + py * dy;
    let c = px * px + py * py - p.radius * p.radius;
    let disc = (b * b - a * c).max(0.0);
    ((-b + disc.sqrt()) / a).clamp(0.0, 1.0)
}
