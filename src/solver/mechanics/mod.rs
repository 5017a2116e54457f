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

mod axial;
mod cg;
mod coarse;
mod dynamic_relaxation;
mod history;
mod lattice;
mod support;
mod total_lagrangian;
mod visibility;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::creep::ChainStep;
use super::geometry::{LatticeFrame, ParticleSet};
use super::kernel::Kernel;
use super::materials::PhaseMaterial;
use super::neighbours::NeighbourList;
use axial::AxialPlane;
use history::History;
pub use support::CoreSupport;
use support::Support;
use total_lagrangian::{PairActivity, TotalLagrangian};
use visibility::Visibility;

/// Which pairs a damaged or cracked particle weakens (docs/model.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairRule {
    /// The seed's η_ij = η_i η_j: a pair stops when one of its ends has failed.
    Ends,
    /// The crack band's visibility rule: a pair passes the weakest stiffness on its segment,
    /// its ends and the particles it crosses, so a cracked particle cuts every pair through it.
    Visibility,
}

/// Which quasi-static solver (docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MechanicsSolverKind {
    TotalLagrangianCg,
    DynamicRelaxation,
}

/// How a particle next to a material interface reads the strain its stress comes from
/// (docs/model.md §6; total_lagrangian_cg).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceStrain {
    /// From the pairs on its own side, where the strain is smooth: the jump of the strain at the
    /// interface stays out of its stress.
    OwnSide,
    /// From every pair of its kernel, as the equilibrium does (earlier releases): the row
    /// against a stiffer inclusion reads a mix of the two sides' strains.
    Kernel,
}

/// The coarse space of the CG preconditioner (docs/model.md §6): the rigid motions of square
/// blocks, or of the parts a crack cuts a block into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoarseSpace {
    /// Each block split into the parts its carrying particles connect (the default): the two
    /// faces of a crack move apart in the coarse space.
    CrackAware,
    /// Each block one rigid body, cracked or not (earlier releases).
    RigidBlocks,
}

/// Where a humidity step's equilibrium solve starts (docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStart {
    /// The last displacement plus the last step's increment, scaled to this step's strain
    /// change (the default).
    Extrapolated,
    /// The last displacement (earlier releases).
    LastState,
}

/// What the slice does along the pile's axis (docs/model.md §6.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// ε_zz = 0 (the seed's): the axis is held, and drying pulls along it.
    PlaneStrain,
    /// ε_zz = ε₀ + κ_x x + κ_y y with zero axial force and moments: a slice of a long pile free
    /// to shorten and bend; the failure check uses the principal stresses in 3D.
    GeneralizedPlaneStrain,
}

/// The step predictor scales the last step's increment by at most this (a step after a jump
/// of the environment starts from a guess no farther out).
const MAX_STEP_EXTRAPOLATION: f64 = 2.0;

/// Fixed-point corrections of the axial plane in one equilibrium solve, at most; each costs
/// one warm-started in-plane solve (measured: about one per solve on D1, docs/model.md §6.1).
const AXIAL_MAX_CORRECTIONS: usize = 50;

/// Numerical options of the mechanics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicsOptions {
    pub solver: MechanicsSolverKind,
    /// Plane strain or generalised plane strain.
    pub plane: Plane,
    /// Equilibrium is reached when ‖f_s − K u‖₂ ≤ tolerance · ‖f_s‖₂ (relative residual force).
    pub tolerance: f64,
    /// Iteration budget of one equilibrium solve.
    pub max_iterations: usize,
    /// Hourglass penalty γ (dimensionless, times E/r²).
    pub hourglass: f64,
    /// How the stress next to a material interface reads its strain.
    pub interface_strain: InterfaceStrain,
    /// Blocks across the diameter of the coarse space of the CG preconditioner (0: block-Jacobi
    /// only).
    pub coarse_blocks: usize,
    /// How the coarse space treats a block that a crack cuts.
    pub coarse_space: CoarseSpace,
    /// Where a humidity step's solve starts.
    pub step_start: StepStart,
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
    /// Corrections of the axial plane (generalised plane strain; 0 otherwise), each one more
    /// in-plane solve, counted in `iterations`.
    pub axial_corrections: usize,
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
    /// The lattice's orientation, for the code that works on lattice cells.
    frame: LatticeFrame,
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
    /// The isotropic in-plane eigenstress (Pa): σ_s = 3Kα(h0 − h), and λ ε_zz in generalised
    /// plane strain.
    shrinkage_stress: Vec<f64>,
    /// The in-plane eigenstress [xx, yy, xy] (Pa) of a material history (ageing, creep;
    /// docs/model.md §5.2), which then holds the shrinkage too.
    eigenstress: Option<Vec<[f64; 3]>>,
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
    /// Secant stiffness factor s of each particle (1 undamaged, 0 cracked through).
    stiffness: Vec<f64>,
    /// The crossed particles of every pair, under [`PairRule::Visibility`].
    visibility: Option<Visibility>,
    /// Displacement components held at zero (grips, a sliding core's particles), if any.
    fixed: Option<Vec<[bool; 2]>>,
    /// The particles outside the body (a sliding core's): held at zero, every pair to them cut.
    held: Vec<bool>,
    /// The motions the energy does not see, removed after each solve.
    rigid: RigidModes,
    tl: TotalLagrangian,
    kernel: Kernel,
}

/// The rigid motions of the body that its energy does not see (docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq)]
enum RigidModes {
    /// A free body: two translations and a rotation.
    Free,
    /// Grips hold it: none.
    None,
    /// A sliding core holds it radially: the rotation about the core's centre.
    RotationAbout([f64; 2]),
}

/// The pair activities of a model's current state, from its fields (so that the operator can
/// be rebuilt while they are borrowed).
fn activity<'a>(
    intact: &'a [bool],
    held: &'a [bool],
    stiffness: &'a [f64],
    visibility: Option<&'a Visibility>,
) -> PairActivity<'a> {
    // (The seed's rule never leaves the lattice masks; only the crack band's damage does.)
    let lattice_exact = visibility.is_none() || stiffness.iter().all(|&s| s == 1.0);
    PairActivity { intact, held, visible: visibility.map(|v| (stiffness, v)), lattice_exact }
}

impl Model {
    /// Removes the rigid motion of the intact particles that the energy does not see
    /// (docs/model.md §6): a free body's mean translation and rotation, a sliding ring's
    /// rotation about its core.
    fn remove_rigid_motion(&self, u: &mut [[f64; 2]]) {
        if self.rigid == RigidModes::None {
            return;
        }
        let active: Vec<usize> = (0..self.topo.n).filter(|&i| self.intact[i] && !self.held[i]).collect();
        if active.is_empty() {
            return;
        }
        let pos = &self.topo.pos;
        // The centre of the rotation and the translation to remove.
        let (cx, cy, tx, ty) = match self.rigid {
            RigidModes::RotationAbout([x, y]) => (x, y, 0.0, 0.0),
            _ => {
                let m = active.len() as f64;
                let (mut cx, mut cy, mut tx, mut ty) = (0.0, 0.0, 0.0, 0.0);
                for &i in &active {
                    cx += pos[i][0];
                    cy += pos[i][1];
                    tx += u[i][0];
                    ty += u[i][1];
                }
                (cx / m, cy / m, tx / m, ty / m)
            }
        };
        // Least-squares rotation ω about the centre: Σ r × (u − t) / Σ |r|².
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
    /// What the last humidity step's solve added to the displacement, and the largest strain
    /// change that drove it: the next step's solve starts from it extrapolated.
    step_increment: Option<(Vec<[f64; 2]>, f64)>,
    /// The α(h0 − h) at the last solve, for the re-solve test.
    solved_strain: Vec<f64>,
    /// The undamaged elastic constants and Young's modulus of each particle.
    base_elastic: Vec<Elastic>,
    base_youngs: Vec<f64>,
    /// The present shrinkage strain α(h0 − h) of each particle.
    shrinkage_strain: Vec<f64>,
    /// Stress [xx, yy, xy] (Pa) of the last solve.
    stress: Vec<[f64; 3]>,
    /// σ_zz (Pa) of the last solve.
    stress_zz: Vec<f64>,
    /// The axial plane, in generalised plane strain.
    axial: Option<AxialPlane>,
    /// The axial eigenstress (Pa) of each particle, damaged: 3Kα(h0 − h), or the history's.
    eigen_zz: Vec<f64>,
    /// Which particles age and creep (the cement phases), and their moduli's factor over the
    /// 28-day ones in the present step (docs/model.md §5.2–5.3).
    cement: Vec<bool>,
    modulus_factor: f64,
    /// What the history and moving moduli have changed since the last solve, as a strain (the
    /// largest creep increment, the moduli's relative change times the largest shrinkage): with
    /// the shrinkage's change, what decides a re-solve.
    pending_strain: f64,
    /// The step's modulus factor, applied at its first solve, and the rebuilds it has caused.
    target_modulus_factor: f64,
    modulus_updates: u64,
    /// The material's history, when it ages or creeps in rate form.
    history: Option<History>,
}

impl Mechanics {
    /// Builds the operators for the real particles of `particles`.
    pub fn new(
        particles: &ParticleSet,
        neighbours: &NeighbourList,
        kernel: &Kernel,
        materials: &[PhaseMaterial],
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
        let materials = &materials[..n];
        let elastic: Vec<Elastic> =
            materials.iter().map(|m| Elastic::new(m.youngs_modulus_pa, m.poisson_ratio)).collect();
        let mut topo = Topology {
            n,
            volume,
            dx: particles.dx,
            frame: particles.frame,
            offsets,
            nbrs,
            grad_raw: pairs.iter().map(|d| d.grad).collect(),
            sep: pairs.iter().map(|d| d.sep).collect(),
            w: pairs.iter().map(|d| d.w).collect(),
            pos: (0..n).map(|i| [particles.x[i], particles.y[i]]).collect(),
            elastic: elastic.clone(),
            youngs: materials.iter().map(|m| m.youngs_modulus_pa).collect(),
        };
        let stencil = lattice::LatticeStencil::detect(&topo);
        if let Some(st) = &stencil {
            st.snap(&mut topo);
        }
        let tl = TotalLagrangian::new(&topo, options.hourglass, stencil, options.interface_strain);
        let base_youngs = topo.youngs.clone();
        let axial = (options.plane == Plane::GeneralizedPlaneStrain).then(|| AxialPlane::new(&topo.pos));
        let model = Model {
            mat: Materials { elastic: elastic.clone(), shrinkage_stress: vec![0.0; n], eigenstress: None },
            density: materials.iter().map(|m| m.density_kg_m3).collect(),
            intact: vec![true; n],
            stiffness: vec![1.0; n],
            visibility: None,
            fixed: None,
            held: vec![false; n],
            rigid: RigidModes::Free,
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
            alpha: materials.iter().map(|m| alpha * m.shrinkage_ratio).collect(),
            u: vec![[0.0; 2]; n],
            step_increment: None,
            solved_strain: vec![0.0; n],
            base_elastic: elastic,
            base_youngs,
            shrinkage_strain: vec![0.0; n],
            stress: vec![[0.0; 3]; n],
            stress_zz: vec![0.0; n],
            axial,
            eigen_zz: vec![0.0; n],
            cement: vec![false; n],
            modulus_factor: 1.0,
            pending_strain: 0.0,
            target_modulus_factor: 1.0,
            modulus_updates: 0,
            history: None,
        }
    }

    /// Marks the particles that age and creep (`cement`) and, with `incremental`, keeps the
    /// material's history in rate form with `chain_units` Kelvin units per particle
    /// (docs/model.md §5.2–5.3). Call before the first step.
    pub fn set_time_dependence(&mut self, cement: Vec<bool>, incremental: bool, chain_units: usize) {
        assert_eq!(cement.len(), self.model.topo.n);
        self.cement = cement;
        let n = self.model.topo.n;
        self.history = incremental.then(|| History::new(n, chain_units));
        if incremental {
            self.model.mat.eigenstress = Some(vec![[0.0; 3]; n]);
        }
    }

    /// Starts a step: the cement's moduli become `modulus_factor` times their 28-day ones (the
    /// operator is rebuilt when that moves), and the creep history, if any, takes the step's
    /// chain coefficients. Follow with [`Self::set_humidity`], the solves, and [`Self::end_step`].
    /// The new moduli take effect at the step's first solve (a step that needs none keeps the
    /// operator it has, so that many short steps do not rebuild it each).
    pub fn begin_step(&mut self, modulus_factor: f64, chain: Option<ChainStep>) {
        let largest = self.shrinkage_strain.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        self.pending_strain += (modulus_factor - self.modulus_factor).abs() / modulus_factor * largest;
        self.target_modulus_factor = modulus_factor;
        if let Some(h) = self.history.as_mut() {
            h.begin(chain, &self.cement, &self.base_elastic);
            self.pending_strain += h.largest_creep_increment();
        }
    }

    /// Brings the cement's moduli to the step's (rebuilding the operator) if they differ;
    /// returns whether they did.
    fn apply_moduli(&mut self) -> bool {
        if self.target_modulus_factor == self.modulus_factor {
            return false;
        }
        self.modulus_factor = self.target_modulus_factor;
        // Only the cement's moduli move: `set_stiffness` rebuilds the operator around them and
        // gives them their eigenstress (the other particles' does not depend on the factor).
        let changes: Vec<(usize, f64)> =
            (0..self.model.topo.n).filter(|&i| self.cement[i]).map(|i| (i, self.model.stiffness[i])).collect();
        self.set_stiffness(&changes);
        self.modulus_updates += 1;
        true
    }

    /// How many times the moving moduli rebuilt the operator.
    pub fn modulus_updates(&self) -> u64 {
        self.modulus_updates
    }

    /// Whether the material keeps a history (ageing or creep in rate form).
    pub fn has_history(&self) -> bool {
        self.history.is_some()
    }

    /// Ends a step: the history takes the strain and stress the step reached.
    pub fn end_step(&mut self) {
        let Some(mut h) = self.history.take() else { return };
        let m = &self.model;
        for i in 0..m.topo.n {
            if !(m.tl.active[i] && m.intact[i]) {
                continue;
            }
            let g = m.tl.gradient_of(&m.topo, &self.u, i);
            let ezz = self.axial.as_ref().map_or(0.0, |a| a.strain_at(m.topo.pos[i]));
            let now = self.undamaged(i);
            let eigen = h.eigenstress(i, &now, self.shrinkage_strain[i]);
            let strain = [g[0], g[3], 0.5 * (g[1] + g[2]), ezz];
            let creep = self.cement[i].then_some(&self.base_elastic[i]);
            h.commit(i, strain, &now, eigen, self.shrinkage_strain[i], creep);
        }
        self.history = Some(h);
    }

    /// The undamaged elastic constants of particle i in the present step.
    fn undamaged(&self, i: usize) -> Elastic {
        let b = self.base_elastic[i];
        let f = if self.cement[i] { self.modulus_factor } else { 1.0 };
        Elastic { lambda: f * b.lambda, mu: f * b.mu, bulk: f * b.bulk }
    }

    /// Chooses which pairs damage weakens (the seed's rule by default).
    pub fn set_pair_rule(&mut self, rule: PairRule) {
        let m = &mut self.model;
        m.visibility = match rule {
            PairRule::Ends => None,
            PairRule::Visibility => Some(Visibility::new(&m.topo)),
        };
        m.tl.rebuild(&m.topo, activity(&m.intact, &m.held, &m.stiffness, m.visibility.as_ref()), None);
        self.solver.on_failure(&self.model, &[]);
    }

    /// Holds the marked displacement components at zero (grips). The body then has no rigid
    /// motion to remove; the caller makes sure the grips remove every rigid mode.
    pub fn set_fixed(&mut self, fixed: Vec<[bool; 2]>) {
        assert_eq!(fixed.len(), self.model.topo.n);
        for (u, f) in self.u.iter_mut().zip(&fixed) {
            for a in 0..2 {
                if f[a] {
                    u[a] = 0.0;
                }
            }
        }
        self.model.fixed = Some(fixed);
        self.model.rigid = RigidModes::None;
    }

    /// Rests the body on a sliding core (docs/model.md §7.5): the particles of `core` leave
    /// the mechanics (held at zero, every pair to them cut) and the particles of the body's face
    /// against it take the core's radial springs, which carry no shear, so that the body can
    /// slide round the core. Call before the first solve.
    pub fn rest_on_core(&mut self, core: &[bool], support: CoreSupport) {
        let m = &mut self.model;
        assert_eq!(core.len(), m.topo.n);
        m.held = core.to_vec();
        for (u, &held) in self.u.iter_mut().zip(core) {
            if held {
                *u = [0.0; 2];
            }
        }
        m.fixed = Some(core.iter().map(|&h| [h, h]).collect());
        m.rigid = RigidModes::RotationAbout(support.centre);
        m.tl.set_support(Support::new(&m.topo.pos, core, support, m.topo.dx));
        m.tl.rebuild(&m.topo, activity(&m.intact, &m.held, &m.stiffness, m.visibility.as_ref()), None);
        self.solver.on_failure(&self.model, &[]);
    }

    /// The particles of the body's face against a sliding core, if it rests on one.
    #[cfg(test)]
    fn core_face(&self) -> Option<&[u32]> {
        self.model.tl.support().map(|s| s.face())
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
        self.model.tl.lattice_in_use()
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
        (0..m.topo.n).map(|i| m.intact[i] && !m.held[i] && !m.tl.active[i]).collect()
    }

    /// σ_zz (Pa) of each particle at the last solve: under plane strain what holding the axis
    /// takes, ν (σ_xx + σ_yy) + E ε_s; under generalised plane strain with the section's axial
    /// strain (docs/model.md §6.1).
    pub fn stress_zz(&self) -> &[f64] {
        &self.stress_zz
    }

    /// The cement's modulus over its 28-day one in the present step (docs/model.md §5.2–5.3).
    pub fn modulus_factor(&self) -> f64 {
        self.modulus_factor
    }

    /// The plane the mechanics solves in.
    pub fn plane(&self) -> Plane {
        self.options.plane
    }

    /// The section's axial strain ε₀ at its centroid and its curvatures κ_x, κ_y (1/m), in
    /// generalised plane strain.
    pub fn axial_strain(&self) -> Option<[f64; 3]> {
        self.axial.as_ref().map(|a| a.strain_and_curvatures())
    }

    /// The axial force and the two moments over the section's radius of gyration, relative to
    /// the force the section would carry with its axis held (0 when balanced), in generalised
    /// plane strain.
    pub fn axial_imbalance(&self) -> Option<f64> {
        self.axial.as_ref().map(|a| self.axial_resultants(a).relative())
    }

    /// The largest principal stress (Pa) of each particle, the one its failure is checked
    /// with: in-plane under plane strain (the seed's), in 3D (the in-plane ones and σ_zz)
    /// under generalised plane strain.
    pub fn max_principal_stress(&self) -> Vec<f64> {
        let axial = self.axial.is_some();
        self.stress
            .par_iter()
            .zip(self.stress_zz.par_iter())
            .map(|(s, &zz)| if axial { max_principal(*s).max(zz) } else { max_principal(*s) })
            .collect()
    }

    /// Whether σ_zz is the largest principal stress of particle i (generalised plane strain):
    /// a crack there would open across the pile's axis.
    pub fn axial_governs(&self, i: usize) -> bool {
        self.axial.is_some() && self.stress_zz[i] > max_principal(self.stress[i])
    }

    /// The eigenstresses of particle i, damaged (docs/model.md §5.2, §6.1): the isotropic
    /// in-plane one — the shrinkage's 3Kα(h0 − h) and, in generalised plane strain, the λ ε_zz
    /// of the section's axial strain —, a history's in-plane tensor, and the axial one.
    fn eigenstress(&self, i: usize) -> (f64, Option<[f64; 3]>, f64) {
        let e = &self.model.mat.elastic[i];
        let ezz = self.axial.as_ref().map_or(0.0, |a| a.strain_at(self.model.topo.pos[i]));
        match &self.history {
            None => {
                let s = 3.0 * e.bulk * self.shrinkage_strain[i];
                (s + e.lambda * ezz, None, s)
            }
            Some(h) => {
                let s = self.model.stiffness[i];
                let t = h.eigenstress(i, &self.undamaged(i), self.shrinkage_strain[i]);
                (e.lambda * ezz, Some([s * t[0], s * t[1], s * t[2]]), s * t[3])
            }
        }
    }

    fn set_eigenstress(&mut self, i: usize) {
        let (iso, tensor, zz) = self.eigenstress(i);
        self.model.mat.shrinkage_stress[i] = iso;
        if let (Some(t), Some(all)) = (tensor, self.model.mat.eigenstress.as_mut()) {
            all[i] = t;
        }
        self.eigen_zz[i] = zz;
    }

    /// Sets σ_s = 3Kα(h0 − h) from the humidity of the real particles. Returns the largest
    /// change of α(h0 − h) since the last solve.
    pub fn set_humidity(&mut self, humidity: &[f64], h0: f64) -> f64 {
        let mut largest = 0.0f64;
        for i in 0..self.model.topo.n {
            let strain = self.alpha[i] * (h0 - humidity[i]);
            self.shrinkage_strain[i] = strain;
            largest = largest.max((strain - self.solved_strain[i]).abs());
        }
        self.refresh_eigenstress();
        largest
    }

    fn refresh_eigenstress(&mut self) {
        for i in 0..self.model.topo.n {
            self.set_eigenstress(i);
        }
    }

    /// The free shrinkage α(h0 − h) of each particle as last set (a contraction when positive).
    pub fn shrinkage_strain(&self) -> &[f64] {
        &self.shrinkage_strain
    }

    /// Whether the shrinkage moved enough since the last solve to need a new one.
    pub fn needs_solve(&self, largest_strain_change: f64) -> bool {
        // Creep and moving moduli change the stress whatever the shrinkage does.
        largest_strain_change.max(self.pending_strain) > self.options.strain_tolerance
    }

    /// Fails the given particles (η = 0): they and every pair touching them stop carrying
    /// load. Irreversible.
    pub fn fail(&mut self, particles: &[usize]) {
        let changes: Vec<(usize, f64)> = particles.iter().map(|&i| (i, 0.0)).collect();
        self.set_stiffness(&changes);
    }

    /// Sets the secant stiffness factor s ∈ [0, 1] of the given particles (damage d = 1 − s,
    /// docs/model.md §7): their elastic constants (and so their shrinkage stress) become s times
    /// the undamaged ones; s = 0 fails them. Damage only grows: a factor above the present one
    /// is a caller's error.
    pub fn set_stiffness(&mut self, changes: &[(usize, f64)]) {
        let m = &mut self.model;
        let touched: Vec<usize> = changes.iter().map(|c| c.0).collect();
        for &(i, s) in changes {
            debug_assert!((0.0..=m.stiffness[i]).contains(&s), "stiffness of {i} from {} to {s}", m.stiffness[i]);
            m.stiffness[i] = s;
            if s == 0.0 {
                m.intact[i] = false;
                continue;
            }
            let f = if self.cement[i] { self.modulus_factor } else { 1.0 };
            let b = self.base_elastic[i];
            let e = Elastic { lambda: s * f * b.lambda, mu: s * f * b.mu, bulk: s * f * b.bulk };
            m.mat.elastic[i] = e;
            m.topo.elastic[i] = e;
            m.topo.youngs[i] = s * f * self.base_youngs[i];
            m.tl.set_moduli(i, e.lambda, e.mu);
        }
        // σ_s = 3Kα(h0 − h) (and λ ε_zz) scale with the moduli.
        for &(i, s) in changes {
            if s > 0.0 {
                self.set_eigenstress(i);
            }
        }
        let m = &mut self.model;
        m.tl.rebuild(&m.topo, activity(&m.intact, &m.held, &m.stiffness, m.visibility.as_ref()), Some(&touched));
        self.solver.on_failure(&self.model, &touched);
    }

    /// Secant stiffness factor of each particle (1 undamaged, 0 failed).
    pub fn stiffness(&self) -> &[f64] {
        &self.model.stiffness
    }

    /// Brings the mechanics to equilibrium with the current shrinkage stress, warm-started from
    /// the last displacement, and updates the stresses.
    pub fn solve(&mut self) -> SolveReport {
        self.solve_capped(self.options.max_iterations)
    }

    /// As [`Self::solve`] after a humidity step whose largest strain change was
    /// `strain_change`: the conjugate gradients start from the last step's increment scaled to
    /// this step's change (drying moves the displacement smoothly from step to step), which
    /// was measured on D1 to halve these solves' iterations (docs/model.md §6). The scale
    /// uses the changes' sizes: a step that reverses the drying (a tide) starts from a wrong
    /// guess, which costs iterations, never the equilibrium.
    pub fn solve_step(&mut self, strain_change: f64) -> SolveReport {
        if self.options.solver != MechanicsSolverKind::TotalLagrangianCg
            || self.options.step_start == StepStart::LastState
        {
            return self.solve();
        }
        let start = self.u.clone();
        if let Some((increment, last_change)) = &self.step_increment {
            let scale = (strain_change / last_change).clamp(0.0, MAX_STEP_EXTRAPOLATION);
            for (u, du) in self.u.iter_mut().zip(increment) {
                u[0] += scale * du[0];
                u[1] += scale * du[1];
            }
        }
        let report = self.solve();
        if strain_change > 0.0 {
            let increment = self.u.iter().zip(&start).map(|(u, s)| [u[0] - s[0], u[1] - s[1]]).collect();
            self.step_increment = Some((increment, strain_change));
        }
        report
    }

    /// As [`Self::solve`] with at most `max_iterations` iterations (the inexact solves of the
    /// failure rounds), never more than the options' budget.
    pub fn solve_capped(&mut self, max_iterations: usize) -> SolveReport {
        let cap = max_iterations.min(self.options.max_iterations);
        self.apply_moduli();
        let mut report = self.solver.solve(&self.model, &mut self.u, &mut self.stress, cap);
        self.update_stress_zz();
        if self.axial.is_some() {
            // The fixed point of the axial plane (docs/model.md §6.1): correct ε_zz from the
            // section's resultants, re-solve in-plane, until the force and moments vanish.
            let mut spent = report.iterations;
            let mut corrections = 0;
            loop {
                let axial = self.axial.as_ref().expect("generalised plane strain");
                let r = self.axial_resultants(axial);
                if r.balanced(self.options.tolerance) {
                    break;
                }
                if corrections == AXIAL_MAX_CORRECTIONS || spent >= cap {
                    report.converged = false;
                    break;
                }
                corrections += 1;
                self.axial.as_mut().expect("generalised plane strain").correct(&r);
                self.refresh_eigenstress();
                let next = self.solver.solve(&self.model, &mut self.u, &mut self.stress, cap - spent);
                spent += next.iterations;
                report = SolveReport { iterations: spent, axial_corrections: corrections, ..next };
                self.update_stress_zz();
            }
        }
        self.solved_strain.copy_from_slice(&self.shrinkage_strain);
        self.pending_strain = 0.0;
        report
    }

    /// σ_zz of every particle from the present in-plane stress (0 where a particle carries
    /// nothing).
    fn update_stress_zz(&mut self) {
        let m = &self.model;
        let axial = self.axial.as_ref();
        self.stress_zz = (0..m.topo.n)
            .into_par_iter()
            .map(|i| {
                if !(m.tl.active[i] && m.intact[i]) {
                    return 0.0;
                }
                let ezz = axial.map_or(0.0, |a| a.strain_at(m.topo.pos[i]));
                let tensor = m.mat.eigenstress.as_ref().map_or([0.0; 3], |t| t[i]);
                let eigen = (m.mat.shrinkage_stress[i], tensor, self.eigen_zz[i]);
                axial::stress_zz(&m.mat.elastic[i], self.stress[i], ezz, eigen)
            })
            .collect();
    }

    fn axial_resultants(&self, axial: &AxialPlane) -> axial::Resultants {
        let m = &self.model;
        let carries: Vec<bool> = (0..m.topo.n).map(|i| m.tl.active[i] && m.intact[i]).collect();
        // The shrinkage's share of the scale counts every particle undamaged: in a body cracked
        // to pieces little carries, and the force must still be small against what drying loads.
        let reference: f64 =
            (0..m.topo.n).map(|i| m.topo.volume * self.base_youngs[i] * self.shrinkage_strain[i].abs()).sum();
        axial.resultants(&m.topo.pos, &m.mat.elastic, &carries, &self.stress_zz, reference, m.topo.volume)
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
    use crate::solver::materials::Materials;
    use crate::solver::meso::Phase;

    fn options() -> MechanicsOptions {
        MechanicsOptions {
            solver: MechanicsSolverKind::TotalLagrangianCg,
            plane: Plane::PlaneStrain,
            tolerance: 1e-10,
            max_iterations: 20_000,
            hourglass: 1.0,
            interface_strain: InterfaceStrain::OwnSide,
            coarse_blocks: 0,
            coarse_space: CoarseSpace::CrackAware,
            step_start: StepStart::Extrapolated,
            strain_tolerance: 0.0,
            round_iterations: 0,
            viscosity_alpha: 1.0,
            viscosity_beta: 0.0,
            artificial_stress: 0.3,
            artificial_stress_exponent: 4,
        }
    }

    /// The paper's material of each phase.
    fn of_phases(phases: &[Phase]) -> Vec<PhaseMaterial> {
        let m = Materials::paper();
        phases.iter().map(|&p| *m.of(p)).collect()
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
        Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options())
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

    /// docs/model.md §6, §7.2: under the crack band's visibility rule the lattice form reads
    /// each pair's factor η from its per-entry table and gives the per-pair operator's forces
    /// (which store η·∇W rounded to f32, hence the looser bound) with particles partly damaged,
    /// cracked through, and the lines of pairs cut between their ends; built in steps by local
    /// rebuilds, it matches one full rebuild.
    #[test]
    fn the_lattice_form_carries_the_crack_bands_pair_factors() {
        for dx in [0.5e-3, 1e-3] {
            let mut m = disk(dx, 1.3);
            m.set_pair_rule(PairRule::Visibility);
            let humidity: Vec<f64> = (0..m.len()).map(|i| 1.0 - 0.3 * (i as f64 * 0.01).sin().abs()).collect();
            m.set_humidity(&humidity, 1.0);
            let n = m.len();
            for stage in 0..2 {
                // A line cracked through, then scattered particles off it partly damaged.
                let changes: Vec<(usize, f64)> = match stage {
                    0 => (0..n).filter(|&i| m.model.topo.pos[i][1].abs() < 0.3 * dx).map(|i| (i, 0.0)).collect(),
                    _ => (0..n)
                        .filter(|&i| i % 13 == 0 && m.stiffness()[i] == 1.0)
                        .map(|i| (i, 0.2 + 0.05 * (i % 7) as f64))
                        .collect(),
                };
                m.set_stiffness(&changes);
                m.set_lattice_operator(true);
                assert!(m.lattice_operator(), "stage {stage}: the lattice form stays in use");
                for terms in [Terms::WithShrinkage, Terms::Stiffness, Terms::HourglassOnly] {
                    let d = operator_difference(&mut m, terms);
                    println!("dx {dx} stage {stage} {terms:?}: {d:.2e}");
                    assert!(d < 1e-7, "relative difference {d:.2e}");
                }
            }
            let table = m.model.tl.lattice_pair_factors().to_vec();
            let m2 = &mut m.model;
            m2.tl.rebuild(&m2.topo, activity(&m2.intact, &m2.held, &m2.stiffness, m2.visibility.as_ref()), None);
            assert_eq!(table, m.model.tl.lattice_pair_factors(), "local rebuilds left a stale factor");
            assert!(table.iter().any(|&e| e > 0.0 && e < 1.0) && table.contains(&0.0));
        }
    }

    /// The lattice operator's rows are split between threads as rayon chooses: its forces are
    /// the same to the bit on 1, 2 and 5 threads, intact and damaged (README: the same preset
    /// gives the same numbers on every machine).
    #[test]
    fn the_lattice_operator_gives_the_same_forces_on_any_number_of_threads() {
        let mut m = disk(0.5e-3, 1.3);
        m.set_pair_rule(PairRule::Visibility);
        let n = m.len();
        let humidity: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * (i as f64 * 0.01).sin().abs()).collect();
        m.set_humidity(&humidity, 1.0);
        let u: Vec<[f64; 2]> =
            (0..n).map(|i| [1e-6 * (i as f64 * 0.37).sin(), 1e-6 * (i as f64 * 0.91).cos()]).collect();
        for stage in 0..2 {
            if stage == 1 {
                let changes: Vec<(usize, f64)> =
                    (0..n).filter(|&i| i % 13 == 0).map(|i| (i, 0.1 * (i % 7) as f64)).collect();
                m.set_stiffness(&changes);
            }
            m.set_lattice_operator(true);
            assert!(m.lattice_operator());
            let forces: Vec<Vec<[f64; 2]>> = [1, 2, 5]
                .iter()
                .map(|&threads| {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
                    let mut out = vec![[0.0; 2]; n];
                    pool.install(|| m.model.tl.apply(&m.model.topo, &m.model.mat, &u, Terms::WithShrinkage, &mut out));
                    out
                })
                .collect();
            assert!(forces[0].iter().any(|f| f[0] != 0.0));
            for f in &forces[1..] {
                let same = f.iter().zip(&forces[0]).all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
                assert!(same, "stage {stage}");
            }
        }
    }

    /// The lattice form keeps one η per pair, at the end it starts from forward, and reads it
    /// from the other end too ([`lattice::LatticeStencil::scatter_pair_values`]): that rests on
    /// the visibility rule giving a pair the same factor, to the bit, from either end, on the
    /// aligned and the turned lattice.
    #[test]
    fn a_pairs_factor_is_the_same_from_either_end() {
        for angle_deg in [0.0f64, 30.0] {
            let dx = 0.5e-3;
            let frame = LatticeFrame::turned(angle_deg.to_radians());
            let particles = ParticleSet::turned_lattice_disk(0.01, dx, 0.0, frame);
            let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
            let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
            let phases = vec![Phase::Mortar; particles.n_real];
            let m = Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options());
            let topo = &m.model.topo;
            let visibility = Visibility::new(topo);
            // Stiffness factors that differ between neighbours, some cracked through.
            let s: Vec<f64> = (0..topo.n)
                .map(|i| if i % 11 == 0 { 0.0 } else { 0.3 + 0.7 * (i as f64 * 0.61).sin().abs() })
                .collect();
            let intact = vec![1.0; topo.n];
            let (mut pairs, mut weakened) = (0, 0);
            for i in 0..topo.n {
                for p in topo.offsets[i]..topo.offsets[i + 1] {
                    let j = topo.nbrs[p] as usize;
                    let q = (topo.offsets[j]..topo.offsets[j + 1])
                        .find(|&q| topo.nbrs[q] as usize == i)
                        .expect("pairs are mutual");
                    let (forward, back) = (visibility.factor(p, i, j, &s), visibility.factor(q, j, i, &s));
                    assert_eq!(forward.to_bits(), back.to_bits(), "lattice at {angle_deg}°: pair {i}-{j}");
                    pairs += 1;
                    weakened += usize::from(forward > 0.0 && forward < visibility.factor(p, i, j, &intact));
                }
            }
            assert!(pairs > 20_000 && weakened > pairs / 4, "{pairs} pairs, {weakened} partly weakened");
        }
    }

    /// Two phases bonded along x = 0 (aggregate, 72 GPa, left; mortar, 28 GPa, right) under a
    /// displacement linear on each side, u_x = ε_side x, u_y = ε_y y: the strain jumps at the
    /// interface. Read from its own side, every particle's stress is exact; read over the whole
    /// kernel, the rows at the interface mix the two strains (docs/model.md §6).
    #[test]
    fn a_particle_next_to_an_interface_reads_its_own_sides_strain() {
        let dx = 0.5e-3;
        let particles = ParticleSet::lattice_disk(0.01, dx, 0.0);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let n = particles.n_real;
        let left = |i: usize| particles.x[i] < -0.25 * dx;
        let phases: Vec<Phase> = (0..n).map(|i| if left(i) { Phase::Aggregate } else { Phase::Mortar }).collect();
        let materials = of_phases(&phases);
        let (eps_left, eps_right, eps_y) = (1e-5, 4e-5, 2e-5);
        let u: Vec<[f64; 2]> = (0..n)
            .map(|i| [if left(i) { eps_left } else { eps_right } * particles.x[i], eps_y * particles.y[i]])
            .collect();
        // Interface rows: within two spacings of x = 0, away from the disk's surface.
        let rows: Vec<usize> =
            (0..n).filter(|&i| particles.x[i].abs() < 2.1 * dx && particles.y[i].abs() < 5e-3).collect();
        let worst = |interface_strain: InterfaceStrain| {
            let m = Mechanics::new(
                &particles,
                &neighbours,
                &kernel,
                &materials,
                2e-4,
                MechanicsOptions { interface_strain, ..options() },
            );
            let stress = m.model.tl.stresses(&m.model.topo, &m.model.mat, &u);
            rows.iter()
                .map(|&i| {
                    let e = Elastic::new(materials[i].youngs_modulus_pa, materials[i].poisson_ratio);
                    let exx = if left(i) { eps_left } else { eps_right };
                    let exact =
                        [e.lambda * (exx + eps_y) + 2.0 * e.mu * exx, e.lambda * (exx + eps_y) + 2.0 * e.mu * eps_y];
                    (0..2)
                        .map(|k| (stress[i][k] - exact[k]).abs() / exact[k].abs())
                        .fold(stress[i][2].abs() / exact[0], f64::max)
                })
                .fold(0.0, f64::max)
        };
        let (own, mixed) = (worst(InterfaceStrain::OwnSide), worst(InterfaceStrain::Kernel));
        println!("worst stress error at the interface rows: own side {own:.2e}, whole kernel {mixed:.3}");
        assert!(own < 1e-5, "own side: stress off by {own:.2e} of the exact");
        assert!(mixed > 0.1, "the whole kernel mixes the strains by only {mixed:.3}");
    }

    /// docs/model.md §7.2: whether a particle has a gradient is a question of its visible
    /// pairs' geometry, not of their damage weights. A particle on a strip's straight surface
    /// whose inward neighbours are all softened to s = 0.2 (its inward pairs carry η = 0.04,
    /// those along the surface 1) keeps its gradient, and it reproduces a linear displacement
    /// field exactly; with those neighbours cracked through it is cut off.
    #[test]
    fn a_particle_behind_damaged_neighbours_keeps_its_gradient() {
        let dx = 0.5e-3;
        let particles = ParticleSet::lattice_strip(0.02, 0.005, dx);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let phases = vec![Phase::Mortar; particles.n_real];
        let mut m = Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options());
        m.set_pair_rule(PairRule::Visibility);
        let pos = m.model.topo.pos.clone();
        let top = pos.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let edge = (0..m.len())
            .filter(|&i| pos[i][1] > top - 1e-9)
            .min_by(|&a, &b| pos[a][0].abs().total_cmp(&pos[b][0].abs()))
            .unwrap();
        let inward: Vec<usize> = m
            .model
            .topo
            .neighbours(edge)
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| pos[j][1] < pos[edge][1] - 0.5 * dx)
            .collect();
        assert!(inward.len() >= 6, "{inward:?}");
        m.set_stiffness(&inward.iter().map(|&j| (j, 0.2)).collect::<Vec<_>>());
        assert!(!m.detached()[edge], "the surface particle lost its gradient behind softened neighbours");
        // The test on the weighted moment (before this release) would have cut it off.
        let weighted = m.model.tl.weighted_moment_over_max_eta(
            &m.model.topo,
            &m.model.stiffness,
            m.model.visibility.as_ref().unwrap(),
            edge,
        );
        println!("weighted moment over max η: {weighted:.3} (threshold {})", total_lagrangian::MIN_MOMENT);
        assert!(weighted < total_lagrangian::MIN_MOMENT, "{weighted}");
        // Exact for a linear field: u = G x gives H = G whatever the weights.
        let g = [[1e-4, 2e-5], [-3e-5, 5e-5]];
        let u: Vec<[f64; 2]> =
            pos.iter().map(|p| [g[0][0] * p[0] + g[0][1] * p[1], g[1][0] * p[0] + g[1][1] * p[1]]).collect();
        let h = m.model.tl.gradient_of(&m.model.topo, &u, edge);
        for (k, want) in [g[0][0], g[0][1], g[1][0], g[1][1]].into_iter().enumerate() {
            assert!((h[k] - want).abs() < 1e-4 * 1e-4, "H[{k}] = {} against {want}", h[k]);
        }
        m.set_stiffness(&inward.iter().map(|&j| (j, 0.0)).collect::<Vec<_>>());
        assert!(m.detached()[edge], "cut off by cracked neighbours, it must have no gradient");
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
        let m2 = &mut m.model;
        m2.tl.rebuild(&m2.topo, activity(&m2.intact, &m2.held, &m2.stiffness, None), None);
        assert_eq!(diag, m.model.tl.diag);
        assert_eq!(l, m.model.tl.l);
        assert_eq!(c, m.model.tl.c_hg);
    }

    /// docs/model.md §7.2: a strip cut across by one column of cracked particles, held at its
    /// ends and shrinking, carries less than 1 % of its uncut stress across the cut under the
    /// visibility rule; under the seed's rule the pairs that reach over the column still carry
    /// a good part of it.
    #[test]
    fn a_cut_one_particle_wide_carries_nothing_under_the_visibility_rule() {
        let particles = ParticleSet::lattice_strip(0.02, 0.005, 0.5e-3);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * 0.5e-3);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let n = particles.n_real;
        let end = particles.x.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let column: Vec<usize> = (0..n).filter(|&i| particles.x[i] == 0.0).collect();
        let mut carried = Vec::new();
        for (rule, cut) in [(PairRule::Visibility, false), (PairRule::Visibility, true), (PairRule::Ends, true)] {
            let phases = vec![Phase::Mortar; n];
            let mut m = Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options());
            m.set_pair_rule(rule);
            let mut fixed: Vec<[bool; 2]> = (0..n).map(|i| [particles.x[i].abs() >= end - 1e-12, false]).collect();
            fixed[(0..n).find(|&i| particles.x[i] <= -end + 1e-12).unwrap()][1] = true;
            m.set_fixed(fixed);
            if cut {
                m.fail(&column);
            }
            m.set_humidity(&vec![0.7; n], 1.0);
            let r = m.solve();
            assert!(r.converged, "{r:?}");
            // σ_xx next to the cut, in the columns at ±dx.
            let beside: Vec<usize> = (0..n).filter(|&i| (particles.x[i].abs() - 0.5e-3).abs() < 1e-9).collect();
            let mean = beside.iter().map(|&i| m.stress()[i][0]).sum::<f64>() / beside.len() as f64;
            carried.push(mean);
        }
        let (whole, visible, seed) = (carried[0], carried[1], carried[2]);
        println!("σ_xx beside the column: uncut {whole:.4e} Pa, cut (visibility) {visible:.4e}, cut (seed's rule) {seed:.4e}");
        assert!(whole > 1e6, "the uncut strip is loaded: {whole:.3e} Pa");
        assert!(
            visible.abs() < 0.01 * whole,
            "the cut carries {:.3} % under the visibility rule",
            100.0 * visible / whole
        );
        assert!(
            seed > 0.1 * whole,
            "the seed's rule was expected to carry over a one-wide cut: {:.3} %",
            100.0 * seed / whole
        );
    }

    #[test]
    fn off_lattice_particles_use_the_pair_operator() {
        let mut particles = ParticleSet::lattice_disk(0.005, 0.5e-3, 0.0);
        particles.x[3] += 0.1e-3;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * 0.5e-3);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let phases = vec![Phase::Mortar; particles.n_real];
        let m = Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options());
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
        let (diff, scale) = displacement_difference(&solutions[0], &solutions[1]);
        assert!(diff < 1e-6 * scale, "difference {diff:.3e} of {scale:.3e}");
    }

    /// The largest distance between two displacement fields, and the largest displacement of
    /// the second (the reference).
    fn displacement_difference(u: &[[f64; 2]], reference: &[[f64; 2]]) -> (f64, f64) {
        let diff = u.iter().zip(reference).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
        let scale = reference.iter().map(|r| r[0].hypot(r[1])).fold(0.0, f64::max);
        (diff, scale)
    }

    /// A disk of 0.25 mm spacing whose mortar has cracked along three chords (partly softened,
    /// s = 0.05, under the visibility rule), drying from its surface; solved from rest.
    fn cracked_disk(coarse_space: CoarseSpace) -> Mechanics {
        let dx = 0.25e-3;
        let particles = ParticleSet::lattice_disk(0.01, dx, 0.0);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let phases = vec![Phase::Mortar; particles.n_real];
        let options = MechanicsOptions { coarse_blocks: 12, coarse_space, tolerance: 1e-7, ..options() };
        let mut m = Mechanics::new(&particles, &neighbours, &kernel, &of_phases(&phases), 2e-4, options);
        m.set_pair_rule(PairRule::Visibility);
        let cracked: Vec<(usize, f64)> = (0..m.len())
            .filter(|&i| {
                let [x, y] = m.model.topo.pos[i];
                y.abs() < 0.3 * dx || (x - 3e-3).abs() < 0.3 * dx || (x + y - 2e-3).abs() < 0.5 * dx
            })
            .map(|i| (i, 0.05))
            .collect();
        m.set_stiffness(&cracked);
        let humidity: Vec<f64> =
            m.model.topo.pos.iter().map(|p| 1.0 - 0.5 * (p[0].hypot(p[1]) / 0.01).powi(4)).collect();
        m.set_humidity(&humidity, 1.0);
        m
    }

    /// docs/model.md §6: across a crack the rigid-block coarse space holds the two faces of a
    /// cut block together, so CG must open the crack by smoothing alone; the crack-aware space
    /// moves the parts apart. Same equilibrium, fewer iterations.
    #[test]
    fn the_crack_aware_coarse_space_reaches_the_same_equilibrium_in_fewer_iterations() {
        let mut solved = Vec::new();
        for space in [CoarseSpace::RigidBlocks, CoarseSpace::CrackAware] {
            let mut m = cracked_disk(space);
            let r = m.solve();
            assert!(r.converged, "{space:?}: {r:?}");
            println!("{space:?}: {} iterations", r.iterations);
            solved.push((r.iterations, m.u.clone(), m.len()));
        }
        let ((rigid, u_rigid, n), (aware, u_aware, _)) = (&solved[0], &solved[1]);
        let (diff, scale) = displacement_difference(u_aware, u_rigid);
        println!("{n} particles; displacement difference {diff:.2e} of {scale:.2e}");
        assert!(
            diff < 1e-5 * scale,
            "the two coarse spaces solve to different displacements: {diff:.3e} of {scale:.3e}"
        );
        assert!(
            (*aware as f64) < 0.8 * *rigid as f64,
            "crack-aware {aware} iterations against rigid blocks {rigid}: expected a fifth fewer at least"
        );
    }

    /// docs/model.md §6: a humidity step's solve starts from the last step's increment scaled
    /// to this step's strain change. Under a field that grows in proportion the extrapolation is
    /// the answer, so the third step needs only a few iterations; the equilibria are those of
    /// solves from the last displacement.
    #[test]
    fn a_steps_solve_starts_from_the_last_steps_increment() {
        let (mut predicted, mut plain) = (disk(1e-3, 1.3), disk(1e-3, 1.3));
        let shape: Vec<f64> = predicted.model.topo.pos.iter().map(|p| (p[0].hypot(p[1]) / 0.01).powi(4)).collect();
        let mut iterations = Vec::new();
        for step in 1..=3 {
            let humidity: Vec<f64> = shape.iter().map(|s| 1.0 - 0.1 * step as f64 * s).collect();
            let change = predicted.set_humidity(&humidity, 1.0);
            plain.set_humidity(&humidity, 1.0);
            let (a, b) = (predicted.solve_step(change), plain.solve());
            assert!(a.converged && b.converged, "step {step}: {a:?} {b:?}");
            iterations.push((a.iterations, b.iterations));
            let (diff, scale) = displacement_difference(&predicted.u, &plain.u);
            assert!(diff < 1e-6 * scale, "step {step}: difference {diff:.3e} of {scale:.3e}");
        }
        println!("iterations (predicted, plain) per step: {iterations:?}");
        let (third_predicted, third_plain) = iterations[2];
        assert!(
            third_predicted * 3 < third_plain,
            "the extrapolated start saved too little: {third_predicted} against {third_plain} iterations"
        );
    }

    /// A mortar ring (10 mm radius) round a 6 mm steel core at 0.5 mm, bonded or resting on the
    /// core's springs (sliding), with a two-level preconditioner.
    fn ring(contact_sliding: bool) -> (Mechanics, Vec<bool>) {
        let (dx, core_radius) = (0.25e-3, 6e-3);
        let particles = ParticleSet::lattice_disk(0.01, dx, 0.0);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());
        let core: Vec<bool> =
            (0..particles.n_real).map(|i| particles.x[i].hypot(particles.y[i]) < core_radius).collect();
        let phases: Vec<Phase> = core.iter().map(|&c| if c { Phase::Aggregate } else { Phase::Mortar }).collect();
        let mut materials = of_phases(&phases);
        for (m, &c) in materials.iter_mut().zip(&core) {
            if c {
                (m.youngs_modulus_pa, m.poisson_ratio, m.shrinkage_ratio) = (200e9, 0.3, 0.0);
            }
        }
        let options = MechanicsOptions { coarse_blocks: 4, tolerance: 1e-9, ..options() };
        let mut m = Mechanics::new(&particles, &neighbours, &kernel, &materials, 2e-4, options);
        if contact_sliding {
            m.rest_on_core(&core, CoreSupport::solid([0.0, 0.0], core_radius, 200e9, 0.3));
        }
        (m, core)
    }

    /// On its sliding core a ring turns freely: a rotation of the mortar round the held core
    /// loads nothing, where the bonded core resists it; both forms of the operator agree with
    /// the springs in; and under a uniform shrinkage the sliding ring settles, its rotation
    /// removed, with the bonded ring's hoop stress through the annulus (an axisymmetric load
    /// puts no shear on the interface, so the two elastic solutions are the same).
    #[test]
    fn a_ring_on_a_sliding_core_turns_freely_and_shrinks_as_the_bonded_one() {
        let mut hoop = Vec::new();
        for sliding in [false, true] {
            let (mut m, core) = ring(sliding);
            let pos = m.model.topo.pos.clone();
            let mortar = |u: &dyn Fn([f64; 2]) -> [f64; 2]| -> Vec<[f64; 2]> {
                pos.iter().zip(&core).map(|(&p, &c)| if c { [0.0; 2] } else { u(p) }).collect()
            };
            let norm = |f: &[[f64; 2]]| -> f64 {
                f.iter().zip(&core).filter(|(_, &c)| !c).map(|(v, _)| v[0] * v[0] + v[1] * v[1]).sum::<f64>().sqrt()
            };
            let mut force = vec![[0.0; 2]; m.len()];
            m.model.tl.apply(
                &m.model.topo,
                &m.model.mat,
                &mortar(&|p| [-1e-4 * p[1], 1e-4 * p[0]]),
                Terms::Stiffness,
                &mut force,
            );
            let turned = norm(&force);
            m.model.tl.apply(
                &m.model.topo,
                &m.model.mat,
                &mortar(&|p| [1e-4 * p[0], 1e-4 * p[1]]),
                Terms::Stiffness,
                &mut force,
            );
            let widened = norm(&force);
            if sliding {
                assert!(
                    turned < 1e-6 * widened,
                    "the sliding ring resists turning: {turned:.3e} against {widened:.3e}"
                );
                assert!(m.core_face().is_some_and(|f| f.len() > 60));
                let difference = operator_difference(&mut m, Terms::Stiffness);
                assert!(difference < 1e-6, "lattice and pair forms differ by {difference:.2e} with the springs");
                m.set_lattice_operator(true);
            } else {
                assert!(turned > 0.1 * widened, "the bonded ring turns too freely: {turned:.3e} against {widened:.3e}");
            }
            m.set_humidity(&vec![0.8; m.len()], 1.0);
            let r = m.solve();
            assert!(r.converged, "sliding {sliding}: {r:?}");
            // The rotation left about the centre, as a mean tangential displacement, against the
            // mean radial one.
            let (mut tangential, mut radial, mut count) = (0.0, 0.0, 0.0);
            let (mut sum, mut n) = (0.0, 0.0);
            for (i, &c) in core.iter().enumerate() {
                let [x, y] = pos[i];
                let r = x.hypot(y);
                if c {
                    if sliding {
                        assert_eq!(m.u[i], [0.0; 2], "a held core particle moved");
                    }
                    continue;
                }
                tangential += (x * m.u[i][1] - y * m.u[i][0]) / r;
                radial += (x * m.u[i][0] + y * m.u[i][1]) / r;
                count += 1.0;
                if (7.5e-3..8.5e-3).contains(&r) {
                    let [sxx, syy, sxy] = m.stress[i];
                    let (cs, sn) = (x / r, y / r);
                    sum += sn * sn * sxx + cs * cs * syy - 2.0 * cs * sn * sxy;
                    n += 1.0;
                }
            }
            assert!(
                (tangential / count).abs() < 1e-6 * (radial / count).abs(),
                "rotation left: {tangential:e} against {radial:e}"
            );
            hoop.push(sum / n);
        }
        // The elastic solution (docs/model.md §7.5) at r = 8 mm, for e = α Δh of the mortar.
        let mortar = of_phases(&[Phase::Mortar])[0];
        let (e_m, nu, (a, b, r)) = (mortar.youngs_modulus_pa, mortar.poisson_ratio, (6e-3f64, 10e-3f64, 8e-3f64));
        let strain = 2e-4 * mortar.shrinkage_ratio * 0.2;
        let compliance = (1.0 + nu) / e_m * ((1.0 - 2.0 * nu) * a * a + b * b) / (b * b - a * a) + 1.3 * 0.4 / 200e9;
        let exact = (1.0 + nu) * strain / compliance * a * a / (b * b - a * a) * (1.0 + b * b / (r * r));
        let (bonded, sliding) = (hoop[0] / exact, hoop[1] / exact);
        println!("hoop stress at r = 8 mm over the elastic solution: bonded {bonded:.4}, sliding {sliding:.4}");
        assert!(
            (bonded - 1.0).abs() < 0.04 && (sliding - 1.0).abs() < 0.04,
            "bonded {bonded:.4}, sliding {sliding:.4}"
        );
    }
}
