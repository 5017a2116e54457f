//! Quasi-static SPH solid mechanics under drying shrinkage (seed §2.2, §3.2 eqs. 15–17;
//! docs/model.md §5–6).
//!
//! Plane strain, small strain, reference configuration fixed: drying takes days and elastic
//! waves cross the disk in ~20 µs, so the mechanics is brought to equilibrium after each
//! humidity change instead of being stepped through real time.
//!
//! Stress of an intact particle: σ = λ tr(ε) I + 2μ ε + σ_s I with the shrinkage stress
//! σ_s = 3 K α (h0 − h) (seed eq. 16, positive = tension; aggregates have α = 0). A failed
//! particle carries nothing, and every pair with a failed end stops interacting (η_ij = η_i η_j,
//! seed eqs. 18–19), so a line of failed particles is a traction-free crack.
//!
//! [`Mechanics`] holds the state (displacement, stress, which particles are intact) and the
//! fixed [`Model`] it is solved on; the equilibrium itself is a strategy behind
//! [`EquilibriumSolver`]:
//! - [`MechanicsSolverKind::TotalLagrangianCg`] (default, [`cg`] on the operator of
//!   [`total_lagrangian`]): corrected-gradient SPH whose forces derive from an energy, solved by
//!   conjugate gradients with a two-level preconditioner ([`coarse`]).
//! - [`MechanicsSolverKind::DynamicRelaxation`] ([`dynamic_relaxation`]): the seed's
//!   formulation, driven to rest by damped dynamic relaxation.
//!
//! Both add the same hourglass penalty against zero-energy modes (docs/model.md §6) and remove
//! the free body's rigid motion after each solve. A new constitutive term goes into the
//! operator as one more [`Terms`] choice; a new solver is one more [`EquilibriumSolver`].

/// Re-slices each named slice to exactly `len` values (`mut`: mutably), so that a loop over
/// `0..len` indexing them runs without bounds checks and vectorises.
macro_rules! exactly {
    ($len:expr; mut $($v:ident),+) => { $(let $v = &mut $v[..$len];)+ };
    ($len:expr; $($v:ident),+) => { $(let $v = &$v[..$len];)+ };
}

mod cg;
mod coarse;
mod dynamic_relaxation;
mod lattice;
mod total_lagrangian;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::geometry::ParticleSet;
use super::kernel::Kernel;
use super::materials::Materials as PhaseMaterials;
use super::meso::Phase;
use super::neighbours::NeighbourList;
use total_lagrangian::TotalLagrangian;

/// Which quasi-static solver (docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MechanicsSolverKind {
    TotalLagrangianCg,
    DynamicRelaxation,
}

/// Numerical options of the mechanics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicsOptions {
    pub solver: MechanicsSolverKind,
    /// Equilibrium is reached when ‖f_s − K u‖₂ ≤ tolerance · ‖f_s‖₂ (relative residual force).
    pub tolerance: f64,
    /// Iteration budget of one equilibrium solve.
    pub max_iterations: usize,
    /// Hourglass penalty γ (dimensionless, times E/r²).
    pub hourglass: f64,
    /// Blocks across the diameter of the coarse space of the CG preconditioner (0: block-Jacobi
    /// only).
    pub coarse_blocks: usize,
    /// Re-solve after a humidity step only when some particle's shrinkage strain α(h0 − h)
    /// moved by more than this since the last solve.
    pub strain_tolerance: f64,
    /// Iteration cap of the re-solves between failure rounds (0: solve each to the tolerance).
    /// When a capped round finds no new failure, a full solve confirms it before time moves on.
    pub round_iterations: usize,
    /// Artificial viscosity α_Π, β_Π (Monaghan) of the seed's formulation.
    pub viscosity_alpha: f64,
    pub viscosity_beta: f64,
    /// Artificial stress ε (Gray, Monaghan & Swift 2001) and exponent n of the seed's formulation.
    pub artificial_stress: f64,
    pub artificial_stress_exponent: i32,
}

/// The outcome of one equilibrium solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    pub iterations: usize,
    /// Final relative residual force ‖f_s − K u‖ / ‖f_s‖.
    pub relative_residual: f64,
    /// Kinetic energy at the end (dynamic relaxation only; 0 for CG), J per m of thickness.
    pub kinetic_energy: f64,
    pub converged: bool,
}

/// Which terms of the energy's gradient ∂Π/∂u one application of the operator includes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Terms {
    /// Elastic, hourglass and shrinkage: at u = 0, minus the shrinkage load f_s.
    WithShrinkage,
    /// Elastic and hourglass: the stiffness K u.
    Stiffness,
    /// The hourglass penalty alone (added to the seed's forces by the dynamic relaxation).
    HourglassOnly,
}

impl Terms {
    fn shrinkage(self) -> bool {
        self == Terms::WithShrinkage
    }
    fn elastic(self) -> bool {
        self != Terms::HourglassOnly
    }
}

/// Lamé constants and bulk modulus of one particle (plane strain uses the 3D constants).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Elastic {
    lambda: f64,
    mu: f64,
    bulk: f64,
}

impl Elastic {
    fn new(e: f64, nu: f64) -> Self {
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        Elastic { lambda, mu, bulk: lambda + 2.0 * mu / 3.0 }
    }
}

/// The fixed geometry of the real particles: neighbour pairs and per-pair kernel data.
struct Topology {
    n: usize,
    volume: f64,
    dx: f64,
    offsets: Vec<usize>,
    nbrs: Vec<u32>,
    /// V_j ∇_i W_ij, uncorrected.
    grad_raw: Vec<[f64; 2]>,
    /// x_j − x_i.
    sep: Vec<[f64; 2]>,
    /// W_ij.
    w: Vec<f64>,
    /// Reference positions.
    pos: Vec<[f64; 2]>,
    elastic: Vec<Elastic>,
    youngs: Vec<f64>,
}

impl Topology {
    fn neighbours(&self, i: usize) -> &[u32] {
        &self.nbrs[self.offsets[i]..self.offsets[i + 1]]
    }
}

/// The geometry of one pair (i, j) as the topology is built.
struct PairGeometry {
    /// V_j ∇_i W_ij.
    grad: [f64; 2],
    /// x_j − x_i.
    sep: [f64; 2],
    /// W_ij.
    w: f64,
}

/// Per-particle material state the operators read.
struct Materials {
    elastic: Vec<Elastic>,
    /// σ_s = 3Kα(h0 − h) (Pa).
    shrinkage_stress: Vec<f64>,
}

/// What every equilibrium solver works on: the fixed geometry and materials, the shrinkage
/// load of the moment, which particles are intact, and the operator built from them.
pub(super) struct Model {
    topo: Topology,
    mat: Materials,
    /// Physical density (kg/m³) of each particle (the seed's formulation evolves it).
    density: Vec<f64>,
    /// η: intact (true) or failed.
    intact: Vec<bool>,
    tl: TotalLagrangian,
    kernel: Kernel,
}

impl Model {
    /// Removes the mean translation and rotation of the intact particles (the free body's
    /// rigid modes, docs/model.md §6), which the energy does not see.
    fn remove_rigid_motion(&self, u: &mut [[f64; 2]]) {
        let active: Vec<usize> = (0..self.topo.n).filter(|&i| self.intact[i]).collect();
        if active.is_empty() {
            return;
        }
        let pos = &self.topo.pos;
        let m = active.len() as f64;
        let (mut cx, mut cy, mut tx, mut ty) = (0.0, 0.0, 0.0, 0.0);
        for &i in &active {
            cx += pos[i][0];
            cy += pos[i][1];
            tx += u[i][0];
            ty += u[i][1];
        }
        let (cx, cy, tx, ty) = (cx / m, cy / m, tx / m, ty / m);
        // Least-squares rotation ω about the centroid: Σ r × (u − t) / Σ |r|².
        let (mut num, mut den) = (0.0, 0.0);
        for &i in &active {
            let (rx, ry) = (pos[i][0] - cx, pos[i][1] - cy);
            num += rx * (u[i][1] - ty) - ry * (u[i][0] - tx);
            den += rx * rx + ry * ry;
        }
        let omega = if den > 0.0 { num / den } else { 0.0 };
        for &i in &active {
            let (rx, ry) = (pos[i][0] - cx, pos[i][1] - cy);
            u[i][0] -= tx - omega * ry;
            u[i][1] -= ty + omega * rx;
        }
    }
}

/// A quasi-static solver: brings the displacement to equilibrium with the model's current
/// shrinkage load. Each solver owns whatever it carries from one solve to the next.
trait EquilibriumSolver: Send {
    /// Solves from the warm start `u` with at most `max_iterations` iterations and writes the
    /// stress [σxx, σyy, σxy] (Pa) of the result into `stress`.
    fn solve(
        &mut self,
        model: &Model,
        u: &mut [[f64; 2]],
        stress: &mut Vec<[f64; 3]>,
        max_iterations: usize,
    ) -> SolveReport;
    /// The given particles have just failed (the model's operator is already rebuilt).
    fn on_failure(&mut self, model: &Model, failed: &[usize]);
}

/// The mechanical state and operators of the real particles.
pub struct Mechanics {
    options: MechanicsOptions,
    model: Model,
    solver: Box<dyn EquilibriumSolver>,
    /// α of each particle (scheme α × phase ratio).
    alpha: Vec<f64>,
    /// Displacement (m).
    u: Vec<[f64; 2]>,
    /// The α(h0 − h) at the last solve, for the re-solve test.
    solved_strain: Vec<f64>,
    /// Stress [xx, yy, xy] (Pa) of the last solve.
    stress: Vec<[f64; 3]>,
}

impl Mechanics {
    /// Builds the operators for the real particles of `particles`.
    pub fn new(
        particles: &ParticleSet,
        neighbours: &NeighbourList,
        kernel: &Kernel,
        phases: &[Phase],
        materials: &PhaseMaterials,
        alpha: f64,
        options: MechanicsOptions,
    ) -> Self {
        let n = particles.n_real;
        let volume = particles.volume();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        let mut nbrs = Vec::new();
        for i in 0..n {
            nbrs.extend(neighbours.of(i).iter().copied().filter(|&j| (j as usize) < n));
            offsets.push(nbrs.len());
        }
        let pairs: Vec<PairGeometry> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let (offsets, nbrs) = (&offsets, &nbrs);
                (offsets[i]..offsets[i + 1]).map(move |p| {
                    let j = nbrs[p] as usize;
                    let (rx, ry) = (particles.x[i] - particles.x[j], particles.y[i] - particles.y[j]);
                    let (gx, gy) = kernel.gradient(rx, ry);
                    PairGeometry {
                        grad: [volume * gx, volume * gy],
                        sep: [-rx, -ry],
                        w: kernel.value((rx * rx + ry * ry).sqrt()),
                    }
                })
            })
            .collect();
        let elastic: Vec<Elastic> = phases[..n]
            .iter()
            .map(|&p| {
                let m = materials.of(p);
                Elastic::new(m.youngs_modulus_pa, m.poisson_ratio)
            })
            .collect();
        let mut topo = Topology {
            n,
            volume,
            dx: particles.dx,
            offsets,
            nbrs,
            grad_raw: pairs.iter().map(|d| d.grad).collect(),
            sep: pairs.iter().map(|d| d.sep).collect(),
            w: pairs.iter().map(|d| d.w).collect(),
            pos: (0..n).map(|i| [particles.x[i], particles.y[i]]).collect(),
            elastic: elastic.clone(),
            youngs: phases[..n].iter().map(|&p| materials.of(p).youngs_modulus_pa).collect(),
        };
        let stencil = lattice::LatticeStencil::detect(&topo);
        if let Some(st) = &stencil {
            st.snap(&mut topo);
        }
        let tl = TotalLagrangian::new(&topo, options.hourglass, stencil);
        let model = Model {
            mat: Materials { elastic, shrinkage_stress: vec![0.0; n] },
            density: phases[..n].iter().map(|&p| materials.of(p).density_kg_m3).collect(),
            intact: vec![true; n],
            tl,
            kernel: *kernel,
            topo,
        };
        let solver: Box<dyn EquilibriumSolver> = match options.solver {
            MechanicsSolverKind::TotalLagrangianCg => Box::new(cg::ConjugateGradient::new(&options)),
            MechanicsSolverKind::DynamicRelaxation => Box::new(dynamic_relaxation::DynamicRelaxation::new(&options)),
        };
        Mechanics {
            options,
            model,
            solver,
            alpha: phases[..n].iter().map(|&p| alpha * materials.of(p).shrinkage_ratio).collect(),
            u: vec![[0.0; 2]; n],
            solved_strain: vec![0.0; n],
            stress: vec![[0.0; 3]; n],
        }
    }

    pub fn options(&self) -> MechanicsOptions {
        self.options
    }

    /// Whether the total-Lagrangian operator runs on the lattice stencil (the default where
    /// the particles are on one lattice) or on the per-pair arrays it is built from. Both give
    /// the same forces to rounding; benchmarks and tests switch between them.
    pub fn set_lattice_operator(&mut self, on: bool) {
        self.model.tl.use_lattice = on;
    }

    /// Whether the lattice stencil's sweeps run in 256-bit vectors (the default where the CPU
    /// has AVX2) or in scalar code, which gives the same numbers; returns whether vectors are in
    /// use. Tests run both paths on every machine.
    pub fn set_vector_sweeps(&mut self, on: bool) -> bool {
        self.model.tl.set_vectors(on)
    }

    /// Whether the lattice stencil is in use.
    pub fn lattice_operator(&self) -> bool {
        self.model.tl.use_lattice && self.model.tl.has_lattice()
    }

    /// Number of (real) particles.
    pub fn len(&self) -> usize {
        self.model.topo.n
    }

    pub fn is_empty(&self) -> bool {
        self.model.topo.n == 0
    }

    /// Displacements (m).
    pub fn displacement(&self) -> &[[f64; 2]] {
        &self.u
    }

    /// Stress [σxx, σyy, σxy] (Pa) at the last solve.
    pub fn stress(&self) -> &[[f64; 3]] {
        &self.stress
    }

    /// η per particle.
    pub fn intact(&self) -> &[bool] {
        &self.model.intact
    }

    /// Intact particles that crack growth has cut off so that no gradient can be formed at
    /// them (a sliver or fragment of a few particles): they carry no stress.
    pub fn detached(&self) -> Vec<bool> {
        let m = &self.model;
        (0..m.topo.n).map(|i| m.intact[i] && !m.tl.active[i]).collect()
    }

    /// Maximum in-plane principal stress (Pa) of each particle.
    pub fn max_principal_stress(&self) -> Vec<f64> {
        self.stress.par_iter().map(|s| max_principal(*s)).collect()
    }

    /// Sets σ_s = 3Kα(h0 − h) from the humidity of the real particles. Returns the largest
    /// change of α(h0 − h) since the last solve.
    pub fn set_humidity(&mut self, humidity: &[f64], h0: f64) -> f64 {
        let mut largest = 0.0f64;
        let mat = &mut self.model.mat;
        for i in 0..self.model.topo.n {
            let strain = self.alpha[i] * (h0 - humidity[i]);
            mat.shrinkage_stress[i] = 3.0 * mat.elastic[i].bulk * strain;
            largest = largest.max((strain - self.solved_strain[i]).abs());
        }
        largest
    }

    /// Whether the shrinkage moved enough since the last solve to need a new one.
    pub fn needs_solve(&self, largest_strain_change: f64) -> bool {
        largest_strain_change > self.options.strain_tolerance
    }

    /// Fails the given particles (η = 0): they and every pair touching them stop carrying
    /// load. Irreversible.
    pub fn fail(&mut self, particles: &[usize]) {
        let m = &mut self.model;
        for &i in particles {
            m.intact[i] = false;
        }
        m.tl.rebuild(&m.topo, &m.intact, Some(particles));
        self.solver.on_failure(&self.model, particles);
    }

    /// Brings the mechanics to equilibrium with the current shrinkage stress, warm-started from
    /// the last displacement, and updates the stresses.
    pub fn solve(&mut self) -> SolveReport {
        self.solve_capped(self.options.max_iterations)
    }

    /// As [`Self::solve`] with at most `max_iterations` iterations (the inexact solves of the
    /// failure rounds), never more than the options' budget.
    pub fn solve_capped(&mut self, max_iterations: usize) -> SolveReport {
        let cap = max_iterations.min(self.options.max_iterations);
        let report = self.solver.solve(&self.model, &mut self.u, &mut self.stress, cap);
        let mat = &self.model.mat;
        for i in 0..self.model.topo.n {
            self.solved_strain[i] = mat.shrinkage_stress[i] / (3.0 * mat.elastic[i].bulk);
        }
        report
    }
}

/// Maximum in-plane principal stress of [σxx, σyy, σxy].
pub fn max_principal(s: [f64; 3]) -> f64 {
    let c = 0.5 * (s[0] + s[1]);
    let r = (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt();
    c + r
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::kernel::KernelKind;

    fn options() -> MechanicsOptions {
        MechanicsOptions {
            solver: MechanicsSolverKind::TotalLagrangianCg,
            tolerance: 1e-10,
            max_iterations: 20_000,
            hourglass: 1.0,
            coarse_blocks: 0,
            strain_tolerance: 0.0,
            round_iterations: 0,
            viscosity_alpha: 1.0,
            viscosity_beta: 0.0,
            artificial_stress: 0.3,
            artificial_stress_exponent: 4,
        }
    }

    /// A small three-phase disk at spacing `dx` and smoothing length `h_over_dx`·dx.
    fn disk(dx: f64, h_over_dx: f64) -> Mechanics {
        let particles = ParticleSet::lattice_disk(0.01, dx, 0.0);
        let kernel = Kernel::new(KernelKind::WendlandC2, h_over_dx * dx);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        // Phases in bands, so that the stiffness varies between neighbours.
        let phases: Vec<Phase> = (0..particles.n_real)
            .map(|i| match ((particles.x[i] * 7e2).sin() * 3.0) as i32 {
                1 => Phase::Itz,
                2 => Phase::Aggregate,
                _ => Phase::Mortar,
            })
            .collect();
        Mechanics::new(&particles, &neighbours, &kernel, &phases, &PhaseMaterials::paper(), 2e-4, options())
    }

    /// The largest difference between the forces of the lattice and the per-pair operator for
    /// a displacement that is not smooth, relative to the largest force.
    fn operator_difference(m: &mut Mechanics, terms: Terms) -> f64 {
        let n = m.len();
        let u: Vec<[f64; 2]> =
            (0..n).map(|i| [1e-6 * (i as f64 * 0.37).sin(), 1e-6 * (i as f64 * 0.91).cos()]).collect();
        let mut forces = [vec![[0.0; 2]; n], vec![[0.0; 2]; n]];
        for (on, out) in [true, false].into_iter().zip(forces.iter_mut()) {
            m.set_lattice_operator(on);
            m.model.tl.apply(&m.model.topo, &m.model.mat, &u, terms, out);
        }
        let scale = forces[1].iter().map(|f| f[0].abs().max(f[1].abs())).fold(0.0, f64::max);
        assert!(scale > 0.0);
        forces[0].iter().zip(&forces[1]).map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs())).fold(0.0, f64::max)
            / scale
    }

    #[test]
    fn lattice_operator_matches_the_pair_operator() {
        for (dx, h_over_dx) in [(0.5e-3, 1.3), (1e-3, 1.3), (0.5e-3, 2.0)] {
            let mut m = disk(dx, h_over_dx);
            assert!(m.lattice_operator(), "a lattice disk has a stencil at h/dx = {h_over_dx}");
            let humidity: Vec<f64> = (0..m.len()).map(|i| 1.0 - 0.3 * (i as f64 * 0.01).sin().abs()).collect();
            m.set_humidity(&humidity, 1.0);
            // Intact; then with a crack line and scattered failures, which leave particles
            // detached (intact but without a gradient) next to failed ones.
            let crack: Vec<usize> =
                (0..m.len()).filter(|&i| m.model.topo.pos[i][1].abs() < 0.3e-3 || i % 17 == 0).collect();
            for stage in 0..2 {
                if stage == 1 {
                    m.fail(&crack);
                    // (With the wider support of h = 2 dx every intact particle keeps a gradient.)
                    if h_over_dx < 1.5 {
                        assert!(m.detached().iter().any(|&d| d), "the failures leave detached particles");
                    }
                }
                for terms in [Terms::WithShrinkage, Terms::Stiffness, Terms::HourglassOnly] {
                    let d = operator_difference(&mut m, terms);
                    println!("dx {dx} h/dx {h_over_dx} stage {stage} {terms:?}: {d:.2e}");
                    // The same numbers summed in another order (and masked): rounding only.
                    assert!(d < 1e-12, "relative difference {d:.2e}");
                }
            }
        }
    }

    /// The scalar path of the lattice sweeps gives the vector path's forces to the bit, intact
    /// and with failures (on a CPU without AVX2 both runs take the scalar path).
    #[test]
    fn scalar_sweeps_match_the_vector_sweeps() {
        let mut m = disk(0.5e-3, 1.3);
        let humidity: Vec<f64> = (0..m.len()).map(|i| 1.0 - 0.3 * (i as f64 * 0.01).sin().abs()).collect();
        m.set_humidity(&humidity, 1.0);
        let n = m.len();
        let u: Vec<[f64; 2]> =
            (0..n).map(|i| [1e-6 * (i as f64 * 0.37).sin(), 1e-6 * (i as f64 * 0.91).cos()]).collect();
        for stage in 0..2 {
            if stage == 1 {
                let crack: Vec<usize> =
                    (0..n).filter(|&i| m.model.topo.pos[i][1].abs() < 0.3e-3 || i % 17 == 0).collect();
                m.fail(&crack);
            }
            for terms in [Terms::WithShrinkage, Terms::Stiffness, Terms::HourglassOnly] {
                let mut forces = [vec![[0.0; 2]; n], vec![[0.0; 2]; n]];
                let mut wide = [false; 2];
                for (k, on) in [true, false].into_iter().enumerate() {
                    wide[k] = m.set_vector_sweeps(on);
                    m.model.tl.apply(&m.model.topo, &m.model.mat, &u, terms, &mut forces[k]);
                }
                println!("stage {stage} {terms:?}: vector path {} against scalar {}", wide[0], wide[1]);
                assert!(!wide[1], "the scalar path was not chosen");
                assert_eq!(forces[0], forces[1], "stage {stage} {terms:?}: the paths differ");
            }
        }
        m.set_vector_sweeps(true);
    }

    /// After failures the operator is rebuilt only around them; the result must be what a
    /// rebuild of everything gives.
    #[test]
    fn local_rebuild_matches_a_full_rebuild() {
        let mut m = disk(0.5e-3, 1.3);
        let first: Vec<usize> = (0..m.len()).filter(|&i| m.model.topo.pos[i][1].abs() < 0.3e-3).collect();
        let second: Vec<usize> = (0..m.len()).filter(|&i| i % 23 == 0).collect();
        m.fail(&first);
        m.fail(&second);
        let (diag, l, c) = (m.model.tl.diag.clone(), m.model.tl.l.clone(), m.model.tl.c_hg.clone());
        m.model.tl.rebuild(&m.model.topo, &m.model.intact, None);
        assert_eq!(diag, m.model.tl.diag);
        assert_eq!(l, m.model.tl.l);
        assert_eq!(c, m.model.tl.c_hg);
    }

    #[test]
    fn off_lattice_particles_use_the_pair_operator() {
        let mut particles = ParticleSet::lattice_disk(0.005, 0.5e-3, 0.0);
        particles.x[3] += 0.1e-3;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * 0.5e-3);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let phases = vec![Phase::Mortar; particles.n_real];
        let m = Mechanics::new(&particles, &neighbours, &kernel, &phases, &PhaseMaterials::paper(), 2e-4, options());
        assert!(!m.lattice_operator());
    }

    /// Both forms reach the same equilibrium.
    #[test]
    fn both_forms_solve_to_the_same_displacement() {
        let mut m = disk(1e-3, 1.3);
        let humidity: Vec<f64> =
            m.model.topo.pos.iter().map(|p| 1.0 - 0.5 * (p[0].hypot(p[1]) / 0.01).powi(4)).collect();
        m.set_humidity(&humidity, 1.0);
        let mut solutions = Vec::new();
        for on in [false, true] {
            m.set_lattice_operator(on);
            m.u.iter_mut().for_each(|u| *u = [0.0; 2]);
            let r = m.solve();
            assert!(r.converged, "lattice {on}: {r:?}");
            solutions.push(m.u.clone());
        }
        let scale = solutions[1].iter().map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
        let diff =
            solutions[0].iter().zip(&solutions[1]).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
        assert!(diff < 1e-6 * scale, "difference {diff:.3e} of {scale:.3e}");
    }
}
