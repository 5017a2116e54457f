//! The solver core: a 2D SPH model of a drying concrete disk (docs/model.md).
//!
//! Physics lives in small modules named for it (geometry, meso-structure, kernel, neighbours,
//! diffusion, mechanics, failure, cracks) behind one [`Simulation`] type. The core knows
//! nothing of presets, recordings, viewers, file watching or the command line: those layers
//! read from it, never the reverse.
//!
//! A new physics is one more [`Effect`]: its stage is built in [`Simulation::new`] only when
//! the scene names it, and stepped in [`Simulation::step`].

pub mod ageing;
pub mod band_cells;
pub mod crack_measures;
pub mod cracks;
pub mod creep;
pub mod diffusion;
pub mod environment;
pub mod failure;
pub mod flaws;
pub mod fracture;
pub mod geometry;
pub mod kernel;
pub mod linalg;
pub mod materials;
pub mod mechanics;
pub mod meso;
pub mod neighbours;
pub mod units;
pub mod verification;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use ageing::Ageing;
use band_cells::{Band, BandCells, CellStress};
use crack_measures::CrackShape;
use cracks::CrackAnalysis;
use creep::{BasicCreep, CreepModel, KelvinChain};
use diffusion::{Diffusion, DiffusionError, DiffusionOptions, DiffusionStepReport, SurfaceHumidity};
use environment::{Environment, Side};
use failure::FailureOptions;
use flaws::StrengthScatter;
use fracture::{CrackModel, SawTooth, SawToothError, Softening};
use geometry::{LatticeFrame, ParticleSet};
use kernel::{Kernel, KernelKind};
use materials::{Materials, PhaseMaterial};
use mechanics::{CoreSupport, Mechanics, MechanicsOptions, PairRule, SolveReport};
use meso::{MesoConfig, MesoError, MesoStructure, Phase, PhaseMap};
use neighbours::NeighbourList;

/// One physics a scene may compute (docs/model.md §8); each needs the one before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// Humidity moving through the disk and out of its surface.
    Diffusion,
    /// The drying-shrinkage stress and the quasi-static mechanics.
    Shrinkage,
    /// Failure of over-stressed particles and the cracks they form.
    Cracking,
    /// Creep of the cement phases (docs/model.md §5.3).
    Creep,
    /// Stiffness and strength growing with the concrete's age (docs/model.md §5.2).
    Ageing,
}

impl Effect {
    /// Every effect, in the order of docs/model.md §8.
    pub const ALL: [Effect; 5] =
        [Effect::Diffusion, Effect::Shrinkage, Effect::Cracking, Effect::Creep, Effect::Ageing];
}

/// The set of effects a scene computes. Only named effects are built and stepped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Effects(u8);

impl Effects {
    /// The set of the listed effects.
    pub fn from_list(list: &[Effect]) -> Self {
        Effects(list.iter().fold(0, |bits, &e| bits | 1 << e as u8))
    }
    pub fn contains(self, effect: Effect) -> bool {
        self.0 & (1 << effect as u8) != 0
    }
    /// The effects in the set, in the order of docs/model.md §8.
    pub fn list(self) -> Vec<Effect> {
        Effect::ALL.into_iter().filter(|&e| self.contains(e)).collect()
    }
}

/// How the humidity of the real particles evolves (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HumidityField {
    /// Diffusion through the body and out of its surface (the seed's).
    Diffusion,
    /// The same humidity everywhere, falling linearly in time from h0 at t = 0 to h_b at the
    /// end: shrinkage without a gradient, for the fracture checks of docs/model.md §7.4.
    Uniform,
    /// The same humidity everywhere, h_b from the first instant on: a shrinkage imposed at once
    /// and held, for the creep checks of docs/model.md §5.3.
    Step,
}

impl HumidityField {
    /// Whether the humidity is prescribed, the same everywhere, instead of diffusing.
    pub fn is_prescribed(self) -> bool {
        self != HumidityField::Diffusion
    }
}

/// The body a scene simulates (docs/model.md §1, §7.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The seed's disk of radius `radius_m`.
    Disk,
    /// A strip gripped at both ends.
    Strip(StripConfig),
    /// The restrained ring of ASTM C1581 in cross-section: the disk of `radius_m` with a core of
    /// `core_radius_m` that takes the aggregate phase's properties (the preset makes them steel's)
    /// and no ITZ, so that the mortar annulus shrinks onto a core that does not; `core_surface`
    /// says how the core's circle meets the lattice, `core_contact` how the mortar holds to it.
    Ring { core_radius_m: f64, core_surface: meso::InclusionSurface, core_contact: CoreContact },
}

/// How the ring's mortar meets its core (docs/model.md §7.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoreContact {
    /// Bonded: the core is part of the body, every pair across its surface carrying shear.
    #[default]
    Bonded,
    /// Sliding: the core leaves the body and holds the mortar's inner face by radial springs of
    /// its own stiffness, without shear; a cell its circle cuts is the mortar of its share.
    Sliding,
}

/// A strip along x, gripped at both ends (u_x = 0 over the grips; u_y held at one grip
/// particle only, so that the grips do not restrain its lateral shrinkage), with a weaker zone
/// at mid-length where its one crack forms (docs/model.md §7.4). Lengths in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripConfig {
    pub length_m: f64,
    pub width_m: f64,
    /// Length of each gripped end beyond its end column (0: the end columns only). Gripped
    /// particles are held (u_x = 0) and never fail: they are in the testing machine's jaws.
    pub grip_m: f64,
    /// Half-width of the weaker zone: the strength falls linearly from its full value at
    /// |x| = weak_zone_m to `weak_strength_ratio` of it at x = 0.
    pub weak_zone_m: f64,
    pub weak_strength_ratio: f64,
}

impl StripConfig {
    /// Whether a particle at x (m) is in a grip: the end columns, at ±`end_m`, and every
    /// particle within `grip_m` of them.
    pub fn grips(&self, x: f64, end_m: f64) -> bool {
        x.abs() >= end_m - self.grip_m * (1.0 + 1e-9)
    }

    /// The strength factor at x (m).
    pub fn strength_factor(&self, x: f64) -> f64 {
        1.0 - (1.0 - self.weak_strength_ratio) * (1.0 - x.abs() / self.weak_zone_m).max(0.0)
    }
}

/// How time advances. The implicit integrators take a geometric ramp of steps, small at first
/// where the surface humidity jumps, growing to `dt_max_s`; the explicit one a fixed step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepping {
    /// A fixed step (s) instead of the ramp; for the explicit integrator it must not exceed
    /// the stability bound.
    pub fixed_dt_s: Option<f64>,
    pub dt_initial_s: f64,
    pub dt_growth: f64,
    pub dt_max_s: f64,
    /// Under a periodic environment (a tide) no step is longer than its period over this.
    pub steps_per_period: usize,
}

/// Fraction of the stability bound the explicit integrator uses when no fixed step is given.
pub const EXPLICIT_SAFETY: f64 = 0.9;

/// Everything a simulation needs, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationConfig {
    pub effects: Effects,
    pub shape: Shape,
    /// Disk radius R (m); for a strip, its half-length (the scene's reach from its centre).
    pub radius_m: f64,
    /// Lattice spacing (m).
    pub dx_m: f64,
    /// Angle of the lattice's axes against the scene's (rad); the disk's lattice only.
    pub lattice_angle_rad: f64,
    /// Random offset of each particle from its lattice point, as a fraction of dx (0: none).
    pub jitter_fraction: f64,
    /// Smoothing length over spacing.
    pub h_over_dx: f64,
    pub kernel: KernelKind,
    pub meso: MesoConfig,
    pub materials: Materials,
    /// Thickness of the ITZ around each aggregate (m; docs/model.md §2).
    pub itz_thickness_m: f64,
    pub humidity_field: HumidityField,
    /// Initial relative humidity h0.
    pub h0: f64,
    /// Boundary relative humidity h_b: the environment's when `environment` is `None`.
    pub h_boundary: f64,
    /// The surroundings' humidity over time (`None`: held at h_b, the seed's; docs/model.md §4.2).
    pub environment: Option<Environment>,
    /// Share of the drying shrinkage that wetting does not take back (docs/model.md §5): the
    /// shrinkage follows (1 − φ) h + φ h_min, h_min the lowest humidity a particle has seen.
    pub irreversible_shrinkage: f64,
    /// Drying time (s).
    pub t_end_s: f64,
    /// Mortar humidity diffusivity Dh (m²/s).
    pub dh_m2_per_s: f64,
    /// Shrinkage coefficient α (per unit relative humidity).
    pub alpha: f64,
    pub diffusion: DiffusionOptions,
    pub time: TimeStepping,
    pub mechanics: MechanicsOptions,
    pub failure: FailureOptions,
    pub fracture: FractureConfig,
    /// Damaged particles closer than this belong to one crack (m; docs/model.md §7, 0.75 mm),
    /// never less than the lattice's direct and diagonal neighbours.
    pub crack_adjacency_m: f64,
    /// A crack counts from this skeleton length (m; docs/model.md §7, 1 mm).
    pub min_crack_length_m: f64,
    /// Under the crack band a damaged particle belongs to a crack from this opening on (m;
    /// docs/model.md §7.8; 0: every damaged particle, the default).
    pub min_crack_opening_m: f64,
    /// Cracks at least this long are dominant (m; docs/model.md §7, assumed 10 mm).
    pub dominant_crack_length_m: f64,
    /// The concrete's age and how it ages (the start age serves creep too; docs/model.md §5.2).
    pub ageing: Ageing,
    /// How the cement phases creep, with `creep` (docs/model.md §5.3).
    pub creep: CreepConfig,
}

/// The creep keys of a scene (docs/model.md §5.3).
#[derive(Clone, Debug, PartialEq)]
pub struct CreepConfig {
    pub model: CreepModel,
    pub basic: BasicCreep,
    /// χ of the effective modulus.
    pub aging_coefficient: f64,
    /// The chain's retardation times (days).
    pub retardation_days: Vec<f64>,
}

impl SimulationConfig {
    /// The distance within which damaged particles belong to one crack: `crack_adjacency_m`,
    /// or the lattice's diagonal neighbours where the lattice is coarser (m).
    pub fn crack_adjacency_radius_m(&self) -> f64 {
        self.crack_adjacency_m.max(LATTICE_ADJACENCY_DX * self.dx_m)
    }

    /// The environment the scene runs in: its own, or held at h_b.
    pub fn resolved_environment(&self) -> Environment {
        self.environment.clone().unwrap_or(Environment::Constant { humidity: self.h_boundary })
    }

    /// The humidity range a run can span, h0 and every humidity of the environment: the fixed
    /// colour scale of its pictures and recordings.
    pub fn humidity_scale(&self) -> (f64, f64) {
        let (lo, hi) = self.resolved_environment().range();
        (lo.min(self.h0), hi.max(self.h0))
    }
}

/// The fracture law of the cracking effect (docs/model.md §7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FractureConfig {
    pub model: CrackModel,
    /// Teeth of the crack band's saw-tooth.
    pub teeth: usize,
    /// The crack band's softening envelope.
    pub softening: Softening,
    /// The largest share of its stress a particle loses in one tooth's drop before its last
    /// (docs/model.md §7.10; 1: the N teeth of the cubic spacing only).
    pub max_tooth_drop: f64,
    /// Where the crack band's damage lives: each particle, or cells of a width in mm
    /// (docs/model.md §7.12).
    pub band: Band,
    /// The scatter of the strength over the scene (docs/model.md §7.7).
    pub scatter: StrengthScatter,
}

impl FractureConfig {
    /// The crack band's saw-tooth of a material at `strength_pa` in a band `band_m` wide: one
    /// particle, or a cell of §7.12 (docs/model.md §7.1).
    fn band_law(&self, material: &PhaseMaterial, strength_pa: f64, band_m: f64) -> Result<SawTooth, SawToothError> {
        SawTooth::softening(
            self.softening,
            material.youngs_modulus_pa,
            strength_pa,
            material.fracture_energy_n_per_m,
            band_m,
            self.teeth,
            self.max_tooth_drop,
        )
    }
}

/// Setup failures.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error(transparent)]
    Meso(#[from] MesoError),
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
    #[error("materials.{phase}.gf_n_per_m: {source}")]
    Softening { phase: &'static str, source: SawToothError },
    #[error("{0}")]
    Invalid(String),
}

/// Failures while stepping.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
}

/// Wall time spent per stage of the solver (docs/model.md §15 `timing`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    pub setup: Duration,
    pub diffusion: Duration,
    pub mechanics: Duration,
    pub failure: Duration,
    pub cracks: Duration,
}

/// Work counts per stage, so a report shows which stages ran (docs/model.md §8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageCounts {
    pub diffusion_steps: u64,
    pub cg_iterations: u64,
    /// Linear humidity solves: one a step, or a humidity-dependent diffusivity's Picard iterates.
    pub humidity_solves: u64,
    pub mechanics_solves: u64,
    pub mechanics_iterations: u64,
    /// Corrections of the axial plane in generalised plane strain (docs/model.md §6.1).
    pub axial_corrections: u64,
    /// Steps that advanced a material history (ageing, creep; §5.1), and rebuilds of the
    /// operator because the cement's moduli moved.
    pub history_steps: u64,
    pub modulus_updates: u64,
    pub failure_checks: u64,
    pub crack_analyses: u64,
}

/// The scalar state of the scene at one step (docs/model.md §7 metrics, §15 `steps`). Metrics of
/// effects a scene does not compute are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepMetrics {
    pub step: u64,
    pub sim_time_s: f64,
    pub mean_humidity: f64,
    /// The environment's humidity at this moment, with `diffusion`.
    pub environment_humidity: Option<f64>,
    /// Total moisture Σ h V over the real particles per unit thickness (m²).
    pub total_moisture_m2: f64,
    pub min_humidity: f64,
    pub max_humidity: f64,
    pub failed_fraction: Option<f64>,
    pub crack_count: Option<usize>,
    /// Total skeleton length of the counted cracks (mm): a thick crack counts once.
    pub crack_length_mm: Option<f64>,
    /// Total spanning-tree length of the counted cracks (mm), about N_failed·dx: the seed's
    /// kind of measure, kept to compare with it.
    pub crack_spanning_tree_mm: Option<f64>,
    pub dominant_cracks: Option<usize>,
    pub max_principal_stress_mpa: Option<f64>,
    /// The largest axial stress σ_zz (MPa), with `shrinkage` (docs/model.md §6.1).
    pub max_axial_stress_mpa: Option<f64>,
    /// Under generalised plane strain with `cracking`: the share of the damaged particles whose
    /// first crack σ_zz drove (a crack across the pile's axis, §6.1; none: nothing damaged).
    pub axial_crack_share: Option<f64>,
    /// With `ageing`: the cement's E(t)/E₂₈ and f_t(t)/f_t,28 at this moment (docs/model.md §5.2).
    pub youngs_factor: Option<f64>,
    pub strength_factor: Option<f64>,
    /// With `creep` or `ageing`: the modulus the last step solved with over E₂₈ — the effective
    /// or incremental one (§5.3).
    pub modulus_factor: Option<f64>,
    /// Share of the real particles with any damage (s < 1), and the energy the fracture law
    /// has dissipated so far per metre of thickness (J/m), with `cracking`.
    pub damaged_fraction: Option<f64>,
    pub dissipated_energy_j_per_m: Option<f64>,
    /// Share of the real particles cracked through (s = 0; under the strength law, failed).
    pub cracked_fraction: Option<f64>,
    /// Opening of the counted cracks from the displacement jump across them (µm): the
    /// skeleton-weighted mean and the largest local value (docs/model.md §7.6).
    pub crack_width_mean_um: Option<f64>,
    pub crack_width_max_um: Option<f64>,
    /// Share of the counted cracks reaching the surface that run radially (none: no such crack).
    pub radial_surface_share: Option<f64>,
    /// Share of the interior mortar cracks' skeleton within 10° of a lattice axis (0.22 when
    /// the directions are isotropic).
    pub lattice_axis_share: Option<f64>,
    /// Equilibria solved in the step that led here, their iterations in total, and the worst
    /// relative residual among them (with `shrinkage`).
    pub equilibria: Option<usize>,
    pub mechanics_iterations: Option<usize>,
    pub worst_residual: Option<f64>,
}

/// What one step did.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// Index of the step just taken (1 for the first).
    pub step: u64,
    /// Simulated time after the step (s).
    pub time_s: f64,
    pub diffusion: Option<DiffusionStepReport>,
    /// Every equilibrium solved in this step: after the humidity change, then after each
    /// round of failures.
    pub equilibria: Vec<SolveReport>,
    /// Particles that cracked through (failed) in this step.
    pub newly_failed: usize,
    /// What the fracture law did in this step, with `cracking`.
    pub fracture: FractureStep,
}

/// The fracture events of one step (docs/model.md §7).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FractureStep {
    /// Drops to the next tooth (a particle cracking through counts once per tooth).
    pub events: usize,
    /// The largest maximum principal stress (Pa) among the particles of the step's first
    /// failure round, before any of them softened: the stress at which this step cracked.
    pub first_round_peak_pa: Option<f64>,
}

/// Mixed into the scene's seed for the particles' jitter (docs/model.md §1), so that the
/// offsets do not repeat the aggregates' draws.
const JITTER_STREAM: u64 = 0x6a09_e667_f3bc_c908;
/// … and the strength's scatter its own (docs/model.md §7.7).
const FLAW_STREAM: u64 = 0xbb67_ae85_84ca_a73b;
/// … and the band's cells theirs (docs/model.md §7.12).
const CELL_STREAM: u64 = 0x3c6e_f372_fe94_f82b;
/// The strength factors of the scatter are rounded to this step, so that particles share
/// their softening laws (a thousandth of the strength, far below any scatter worth drawing).
const SCATTER_STEP: f64 = 1e-3;

/// Damaged particles closer than this many spacings always belong to one crack (the lattice's
/// direct and diagonal neighbours, docs/model.md §7): the floor of `crack_adjacency_m` on a
/// lattice too coarse to resolve it.
pub const LATTICE_ADJACENCY_DX: f64 = 1.5;

/// The crack analysis of one step.
struct CachedCracks {
    step: u64,
    analysis: CrackAnalysis,
}

/// The saw-tooth of every phase and how far along it each particle is (docs/model.md §7).
struct FractureState {
    /// The distinct saw-tooth laws of the scene (one per breakable phase and strength).
    laws: Vec<SawTooth>,
    /// Which law each real particle follows (`None`: never fails).
    law_of: Vec<Option<u32>>,
    /// The present tooth of each real particle.
    tooth: Vec<u16>,
    /// The energy dissipated so far.
    energy: EnergyBook,
    /// Particles whose first crack σ_zz drove (generalised plane strain, docs/model.md §6.1).
    axial_first: usize,
    /// The cells that share a band's damage, and each cell's own law once it has cracked
    /// (its band as wide as the cell across its crack; docs/model.md §7.12).
    cells: Option<BandCells>,
    cell_law: Vec<Option<u32>>,
    /// Each cell's band width (m), set at its first crack, and its crack's normal.
    cell_width_m: Vec<f64>,
    cell_normal: Vec<[f64; 2]>,
}

impl FractureState {
    /// The band width (m) of cell c at its first crack, of normal `normal`, the cells cracked
    /// so far read from their laws (docs/model.md §7.12, [`BandCells::band_m`]).
    fn cell_band_m(&self, c: usize, normal: [f64; 2], particles: &ParticleSet) -> f64 {
        let cells = self.cells.as_ref().expect("cells");
        let cracked = |j: usize| self.cell_law[j].is_some();
        cells.band_m(c, normal, cracked, &particles.x, &particles.y, particles.dx)
    }

    /// After cell c's first crack, the cracked cells it touches along their cracks share their
    /// length with it: each whose band is now wider continues its softening on the wider
    /// band's envelope from the tooth it is on (docs/model.md §7.12, [`SawTooth::continued`]).
    /// Under the normal spread a cell's width reads no other cell and no cell has touching
    /// cells, so nothing widens.
    fn widen_touching(
        &mut self,
        c: usize,
        particles: &ParticleSet,
        config: &FractureConfig,
        materials: &[PhaseMaterial],
        strength_pa: &mut [Option<f64>],
    ) {
        let touching: Vec<usize> =
            self.cells.as_ref().expect("cells").touching(c).iter().map(|&j| j as usize).collect();
        for j in touching {
            let Some(old) = self.cell_law[j] else { continue };
            let h = self.cell_band_m(j, self.cell_normal[j], particles);
            if h <= self.cell_width_m[j] {
                continue;
            }
            let members = self.cells.as_ref().expect("cells").members(j);
            let Some(k) =
                members.iter().filter(|&&i| strength_pa[i as usize].is_some()).map(|&i| self.tooth[i as usize]).max()
            else {
                continue;
            };
            let first = members[0] as usize;
            let old_law = &self.laws[old as usize];
            let wider = config
                .band_law(&materials[first], old_law.strength_pa[0], h)
                .expect("no cell is wider than the band checked at setup");
            let law = old_law.continued(k as usize, &wider, config.softening, materials[first].youngs_modulus_pa);
            self.laws.push(law);
            let index = u32::try_from(self.laws.len() - 1).expect("fewer than 2³² laws");
            let law = &self.laws[index as usize];
            for &i in members {
                let i = i as usize;
                if strength_pa[i].is_some() {
                    self.law_of[i] = Some(index);
                    strength_pa[i] = Some(law.strength_pa[self.tooth[i] as usize]);
                }
            }
            self.cell_law[j] = Some(index);
            self.cell_width_m[j] = h;
        }
    }
}

/// The SPH gradient spreads a one-particle band's opening over about this many spacings: on
/// the gripped strip the displacement jump across its crack is 1.93–1.99 times the band's
/// inelastic strain times dx, at dx = 1 and 0.5 mm alike (docs/model.md §7.4, §7.8).
const BAND_OPENING_SPREAD: f64 = 2.0;

/// The fracture energy dissipated so far: in all (J per m of thickness) and by each real
/// particle (J/m³). Its own field of [`FractureState`], so that it is booked while a law is
/// borrowed.
struct EnergyBook {
    total_j_per_m: f64,
    per_particle_j_per_m3: Vec<f64>,
}

impl EnergyBook {
    /// Books the energy density `j_per_m3` that particle `i` of cell volume `volume_m2` (per m
    /// of thickness) releases in one drop of its saw-tooth.
    fn dissipate(&mut self, i: usize, j_per_m3: f64, volume_m2: f64) {
        self.per_particle_j_per_m3[i] += j_per_m3;
        self.total_j_per_m += j_per_m3 * volume_m2;
    }
}

/// A drying concrete disk: particles, meso-structure, fields and the stages that step them.
pub struct Simulation {
    config: SimulationConfig,
    particles: ParticleSet,
    kernel: Kernel,
    neighbours: NeighbourList,
    meso: MesoStructure,
    phases: Vec<Phase>,
    /// Each particle's material: its phase's, blended for the ITZ layer it fills in part.
    materials: Vec<PhaseMaterial>,
    /// Relative humidity of every particle, boundary ones included.
    humidity: Vec<f64>,
    /// The lowest humidity each real particle has seen, for the irreversible shrinkage.
    lowest_humidity: Vec<f64>,
    environment: Environment,
    diffusion: Option<Diffusion>,
    mechanics: Option<Mechanics>,
    /// The strength of each real particle's present tooth (`None`: never fails, or cracked
    /// through).
    strength_pa: Vec<Option<f64>>,
    /// The fracture law's state, with `cracking`.
    fracture: Option<FractureState>,
    /// Neighbours within [`SimulationConfig::crack_adjacency_radius_m`], for the crack analysis.
    adjacency: Option<NeighbourList>,
    /// The crack analysis of the current step, computed on demand.
    crack_cache: Option<CachedCracks>,
    /// The equilibria of the last step.
    last_equilibria: Vec<SolveReport>,
    /// The creep chain, with `creep` and `kelvin_chain` (docs/model.md §5.3).
    chain: Option<KelvinChain>,
    /// The time the mechanics' last step ended at (s): where the next one starts.
    mechanics_time_s: f64,
    time_s: f64,
    step: u64,
    nominal_dt: f64,
    timings: StageTimings,
    counts: StageCounts,
    warnings: Vec<String>,
}

impl Simulation {
    /// Builds the scene: lattice, meso-structure, phases, neighbour lists and the operators of
    /// the named effects.
    pub fn new(config: SimulationConfig) -> Result<Self, SetupError> {
        let started = Instant::now();
        if !(config.radius_m > 0.0 && config.dx_m > 0.0 && config.dx_m < config.radius_m) {
            return Err(SetupError::Invalid(format!(
                "geometry: need 0 < dx < R, got dx = {} m, R = {} m",
                config.dx_m, config.radius_m
            )));
        }
        let kernel = Kernel::new(config.kernel, config.h_over_dx * config.dx_m);
        let diffuses = config.effects.contains(Effect::Diffusion) && config.humidity_field == HumidityField::Diffusion;
        let ring = if diffuses {
            config.diffusion.boundary.ring_thickness(config.diffusion.operator, kernel.support())
        } else {
            0.0
        };
        let mut particles = match config.shape {
            Shape::Disk | Shape::Ring { .. } => ParticleSet::turned_lattice_disk(
                config.radius_m,
                config.dx_m,
                ring,
                LatticeFrame::turned(config.lattice_angle_rad),
            ),
            Shape::Strip(s) => ParticleSet::lattice_strip(s.length_m, s.width_m, config.dx_m),
        };
        if config.jitter_fraction > 0.0 {
            // Its own stream of the scene's seed, apart from the aggregates' draws.
            particles.jitter(config.jitter_fraction, config.meso.seed ^ JITTER_STREAM);
        }
        let (meso, itz_thickness, surface) = match config.shape {
            // The ring's core is one inclusion at the centre, against the mortar directly.
            Shape::Ring { core_radius_m, core_surface, .. } => (
                MesoStructure {
                    aggregates: vec![meso::Aggregate { x: 0.0, y: 0.0, radius: core_radius_m }],
                    area_fraction: (core_radius_m / config.radius_m).powi(2),
                    attempts: 0,
                },
                0.0,
                core_surface,
            ),
            _ => (
                meso::generate(&config.meso, config.radius_m)?,
                config.itz_thickness_m,
                meso::InclusionSurface::Staircase,
            ),
        };
        let PhaseMap { phases, share } = meso::assign_phases(&particles, &meso, itz_thickness, surface);
        let materials = config.materials.of_particles(&phases, &share);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());

        let mut humidity = vec![config.h0; particles.len()];
        let environment = config.resolved_environment();
        let diffusion = if diffuses {
            let diffusivity: Vec<f64> = materials.iter().map(|m| config.dh_m2_per_s * m.diffusivity_ratio).collect();
            let mut d = Diffusion::new(&particles, &neighbours, &kernel, &diffusivity, config.diffusion)?;
            for &g in d.held() {
                humidity[g as usize] = environment.humidity_at(0.0, Side::After);
            }
            if !config.diffusion.integrator.is_implicit() {
                if let Some(dt) = config.time.fixed_dt_s {
                    d.check_explicit_step(dt)?;
                }
            }
            Some(d)
        } else {
            None
        };

        let mut diffusion = diffusion;
        let nominal_dt = match (config.time.fixed_dt_s, diffusion.as_mut()) {
            (Some(dt), _) => dt,
            (None, Some(d)) if !d.options().integrator.is_implicit() => EXPLICIT_SAFETY * d.explicit_bound(),
            _ => config.time.dt_initial_s,
        };

        // A sliding core leaves the body: its whole cells are held out of the mechanics, and a
        // cell its circle cuts is the mortar of its share, the rest void (docs/model.md §7.5).
        let sliding_core = match config.shape {
            Shape::Ring { core_radius_m, core_contact: CoreContact::Sliding, .. } => {
                let held: Vec<bool> =
                    (0..particles.n_real).map(|i| phases[i] == Phase::Aggregate && share[i] >= 1.0).collect();
                let steel = config.materials.aggregate;
                Some((
                    held,
                    CoreSupport::solid([0.0, 0.0], core_radius_m, steel.youngs_modulus_pa, steel.poisson_ratio),
                ))
            }
            _ => None,
        };
        let void_blend: Option<Vec<PhaseMaterial>> = sliding_core.as_ref().map(|_| {
            (0..materials.len())
                .map(|i| match phases[i] {
                    Phase::Aggregate => config.materials.mortar.with_share(1.0 - share[i]),
                    _ => materials[i],
                })
                .collect()
        });
        let mechanical_materials = void_blend.as_deref().unwrap_or(&materials);
        let mut mechanics = config.effects.contains(Effect::Shrinkage).then(|| {
            Mechanics::new(&particles, &neighbours, &kernel, mechanical_materials, config.alpha, config.mechanics)
        });
        if let (Some((held, support)), Some(m)) = (&sliding_core, mechanics.as_mut()) {
            m.rest_on_core(held, *support);
        }
        let grips = match config.shape {
            Shape::Strip(strip) => Some(strip_grips(&particles, &strip)),
            _ => None,
        };
        if let (Some(grips), Some(m)) = (&grips, mechanics.as_mut()) {
            m.set_fixed(held_components(&particles, grips));
        }
        let fracture = if config.effects.contains(Effect::Cracking) {
            let state = fracture_state(&config, &particles, &phases, &materials, grips.as_deref())?;
            if config.fracture.model == CrackModel::CrackBand {
                if let Some(m) = mechanics.as_mut() {
                    m.set_pair_rule(PairRule::Visibility);
                }
            }
            Some(state)
        } else {
            None
        };
        let strength_pa = match &fracture {
            Some(f) => f.law_of.iter().map(|l| l.map(|l| f.laws[l as usize].strength_pa[0])).collect(),
            None => materials[..particles.n_real].iter().map(|m| m.tensile_strength_pa).collect(),
        };
        let creeps = config.effects.contains(Effect::Creep);
        let chain = if creeps && config.creep.model == CreepModel::KelvinChain {
            let c = &config.creep;
            Some(
                KelvinChain::fit(c.basic, config.ageing.start_age_days, &c.retardation_days)
                    .map_err(|e| SetupError::Invalid(e.to_string()))?,
            )
        } else {
            None
        };
        if let Some(m) = mechanics.as_mut() {
            let ages = config.effects.contains(Effect::Ageing);
            if creeps || ages {
                // The cement phases age and creep; aggregates (and the ring's steel core) do not.
                let cement = phases[..particles.n_real].iter().map(|&p| p != Phase::Aggregate).collect();
                let units = chain.as_ref().map_or(0, |c| c.retardation_days.len());
                m.set_time_dependence(cement, ages || chain.is_some(), units);
            }
        }
        let adjacency = config.effects.contains(Effect::Cracking).then(|| {
            NeighbourList::build(
                &particles.x[..particles.n_real],
                &particles.y[..particles.n_real],
                config.crack_adjacency_radius_m() * (1.0 + 1e-9),
            )
        });

        let lowest_humidity = humidity[..particles.n_real].to_vec();
        let mut sim = Simulation {
            config,
            particles,
            kernel,
            neighbours,
            meso,
            phases,
            materials,
            lowest_humidity,
            humidity,
            environment,
            diffusion,
            mechanics,
            strength_pa,
            fracture,
            adjacency,
            crack_cache: None,
            last_equilibria: Vec::new(),
            chain,
            mechanics_time_s: 0.0,
            time_s: 0.0,
            step: 0,
            nominal_dt,
            timings: StageTimings::default(),
            counts: StageCounts::default(),
            warnings: Vec::new(),
        };
        if sim.chain.is_some() && sim.config.t_end_s / ageing::SECONDS_PER_DAY > creep::FIT_HORIZON_DAYS {
            sim.warnings.push(format!(
                "the creep chain is fitted to Model Code 2010 for loads held up to {} days; this run dries {:.0} days, so its later creep is the chain's extrapolation (docs/model.md §5.3)",
                creep::FIT_HORIZON_DAYS,
                sim.config.t_end_s / ageing::SECONDS_PER_DAY
            ));
        }
        sim.timings.setup = started.elapsed();
        Ok(sim)
    }

    pub fn config(&self) -> &SimulationConfig {
        &self.config
    }
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }
    pub fn meso(&self) -> &MesoStructure {
        &self.meso
    }
    /// Phase of each real particle.
    pub fn phases(&self) -> &[Phase] {
        &self.phases[..self.particles.n_real]
    }
    /// Relative humidity of each real particle.
    pub fn humidity(&self) -> &[f64] {
        &self.humidity[..self.particles.n_real]
    }
    /// Relative humidity of every particle, boundary ones after the real ones.
    pub fn humidity_all(&self) -> &[f64] {
        &self.humidity
    }
    /// The environment's humidity now (after any jump at this moment).
    pub fn environment_humidity(&self) -> f64 {
        self.environment.humidity_at(self.time_s, Side::After)
    }
    /// Mean humidity over the real particles (all have the same volume).
    pub fn mean_humidity(&self) -> f64 {
        let h = self.humidity();
        h.iter().sum::<f64>() / h.len() as f64
    }
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    pub fn step_count(&self) -> u64 {
        self.step
    }
    pub fn timings(&self) -> StageTimings {
        self.timings
    }
    pub fn counts(&self) -> StageCounts {
        self.counts
    }
    /// Warnings raised so far (unconverged solves, …), in order.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
    pub fn is_finished(&self) -> bool {
        self.time_s >= self.config.t_end_s * (1.0 - 1e-12)
    }
    /// The explicit stability bound (s), if the diffusion stage exists.
    pub fn explicit_bound_s(&mut self) -> Option<f64> {
        self.diffusion.as_mut().map(|d| d.explicit_bound())
    }

    /// A separate mechanics for this scene's particles, phases and materials with other
    /// options (studies and tests that solve the mechanics for a prescribed humidity).
    pub fn build_mechanics(&self, options: MechanicsOptions) -> Mechanics {
        let (p, c) = (&self.particles, &self.config);
        Mechanics::new(p, &self.neighbours, &self.kernel, &self.materials, c.alpha, options)
    }

    /// The mechanics, when the scene has `shrinkage`.
    pub fn mechanics(&self) -> Option<&Mechanics> {
        self.mechanics.as_ref()
    }

    /// Damage d = 1 − s of each real particle (1 cracked through; the seed's model has only 0
    /// and 1), when the scene has `cracking`.
    pub fn damage(&self) -> Option<Vec<f32>> {
        if !self.config.effects.contains(Effect::Cracking) {
            return None;
        }
        self.mechanics.as_ref().map(|m| m.stiffness().iter().map(|&s| (1.0 - s) as f32).collect())
    }

    /// The centre (m) of the cell each real particle shares its damage with under
    /// `cracks.band_cell_mm` (docs/model.md §7.12; `None` for a particle that never fails),
    /// when the scene has such cells.
    pub fn band_cell_centres(&self) -> Option<Vec<Option<[f64; 2]>>> {
        let cells = self.fracture.as_ref()?.cells.as_ref()?;
        Some((0..self.particles.n_real).map(|i| cells.cell_of(i).map(|c| cells.centre(c))).collect())
    }

    /// The strength (Pa) of each real particle's present tooth: its phase's strength times its
    /// scatter factor until it first cracks (`None`: never fails, or cracked through).
    pub fn strength_pa(&self) -> &[Option<f64>] {
        &self.strength_pa
    }

    /// The intact 28-day tensile strength (Pa) of each real particle: its phase's, times its
    /// scatter factor (docs/model.md §7.7) and a strip's weak zone (§7.4); `None` where it never
    /// fails (aggregate, steel, grips). Unlike `strength_pa` it stays as the particle softens:
    /// the flaws the scene was drawn with. With `cracking`.
    pub fn intact_strength_pa(&self) -> Option<Vec<Option<f64>>> {
        let f = self.fracture.as_ref()?;
        Some(f.law_of.iter().map(|law| law.map(|k| f.laws[k as usize].strength_pa[0])).collect())
    }

    /// The energy dissipated by fracture so far (J per m of thickness), with `cracking`.
    pub fn dissipated_energy_j_per_m(&self) -> Option<f64> {
        self.fracture.as_ref().map(|f| f.energy.total_j_per_m)
    }

    /// The fracture energy each real particle has dissipated so far per unit crack area of a
    /// band one particle wide (J/m², its energy density times dx; docs/model.md §7.1): its
    /// phase's G_f once it has cracked through, whatever the spacing, so that a crack crossing
    /// a row of particles sums to G_f along the row. With `cracking`.
    pub fn dissipated_energy_j_per_m2(&self) -> Option<Vec<f64>> {
        let f = self.fracture.as_ref()?;
        Some(f.energy.per_particle_j_per_m3.iter().map(|e| e * self.particles.dx).collect())
    }

    /// Under the crack band, each real particle's crack opening (m; docs/model.md §7.8): the
    /// inelastic share of its equivalent strain, σ1/(s E) (1 − s) at the present stress, over
    /// the width the SPH gradient spreads a one-particle band across ([`BAND_OPENING_SPREAD`]
    /// spacings); infinite once cracked through, 0 where undamaged or closed. `None` without
    /// the crack band.
    pub fn crack_openings_m(&self) -> Option<Vec<f64>> {
        let (Some(m), Some(_)) = (self.mechanics.as_ref(), self.fracture.as_ref()) else { return None };
        if self.config.fracture.model != CrackModel::CrackBand {
            return None;
        }
        let dx = self.config.dx_m;
        let mut band = vec![BAND_OPENING_SPREAD * dx; self.particles.n_real];
        let mut principal = m.max_principal_stress();
        if let Some(f) = self.fracture.as_ref() {
            if let Some(cells) = f.cells.as_ref() {
                // A cell's band opens as one: its mean stress, spread over its width and the
                // spacing the gradient adds at its faces (dx + dx for one particle; §7.12).
                let cs = cells.read(m);
                for i in 0..self.particles.n_real {
                    if let Some(c) = cells.cell_of(i).filter(|&c| f.cell_width_m[c] > 0.0) {
                        band[i] = f.cell_width_m[c] + dx;
                        principal[i] = cs[c].sigma1_pa;
                    }
                }
            }
        }
        let factor = m.modulus_factor();
        let openings = m
            .stiffness()
            .iter()
            .zip(&principal)
            .zip(&self.materials)
            .zip(&band)
            .map(|(((&s, &sigma1), material), &band)| {
                if s >= 1.0 {
                    0.0
                } else if s == 0.0 {
                    f64::INFINITY
                } else {
                    band * (sigma1 / (s * factor * material.youngs_modulus_pa)).max(0.0) * (1.0 - s)
                }
            })
            .collect();
        Some(openings)
    }

    /// The cracks of the current state (docs/model.md §7), when the scene has `cracking`;
    /// computed once per step.
    pub fn cracks(&mut self) -> Option<&CrackAnalysis> {
        let (Some(m), Some(adjacency)) = (self.mechanics.as_ref(), self.adjacency.as_ref()) else { return None };
        if self.crack_cache.as_ref().map(|c| c.step) != Some(self.step) {
            let t0 = Instant::now();
            // The seed's cracks are its failed particles; the crack band's are its damaged
            // ones, past their peak (a band that softens is a crack that has opened a little).
            let failed: Vec<bool> = match self.config.fracture.model {
                CrackModel::Strength => m.intact().iter().map(|&ok| !ok).collect(),
                CrackModel::CrackBand if self.config.min_crack_opening_m > 0.0 => {
                    let min = self.config.min_crack_opening_m;
                    self.crack_openings_m().expect("the crack band has openings").iter().map(|&w| w >= min).collect()
                }
                CrackModel::CrackBand => m.stiffness().iter().map(|&s| s < 1.0).collect(),
            };
            let analysis = cracks::analyse(
                &self.particles,
                adjacency,
                self.phases(),
                &failed,
                self.config.min_crack_length_m,
                self.config.dominant_crack_length_m,
            );
            self.timings.cracks += t0.elapsed();
            self.counts.crack_analyses += 1;
            self.crack_cache = Some(CachedCracks { step: self.step, analysis });
        }
        self.crack_cache.as_ref().map(|c| &c.analysis)
    }

    /// The shape of the current state's counted cracks (docs/model.md §7.6): direction against
    /// the lattice, opening, radial surface cracks. Computed when asked ([`Self::metrics`] asks
    /// at every recorded step), its time counted with the crack analysis'.
    pub fn crack_shape(&mut self) -> Option<CrackShape> {
        self.cracks()?;
        let t0 = Instant::now();
        let shape = self.crack_shape_cached();
        self.timings.cracks += t0.elapsed();
        shape
    }

    /// [`Self::crack_shape`] when [`Self::cracks`] has run for this step.
    pub fn crack_shape_cached(&self) -> Option<CrackShape> {
        let (m, analysis) = (self.mechanics.as_ref()?, self.cracks_cached()?);
        // The ring's through-cracks cross its mid-annulus.
        let across = match self.config.shape {
            Shape::Ring { core_radius_m, .. } => Some(0.5 * (core_radius_m + self.config.radius_m)),
            _ => None,
        };
        Some(crack_measures::measure(
            &self.particles,
            &self.phases,
            analysis,
            m.displacement(),
            m.shrinkage_strain(),
            across,
            self.config.crack_adjacency_radius_m(),
        ))
    }

    /// The crack analysis of the current step if [`Self::cracks`] has computed it.
    pub fn cracks_cached(&self) -> Option<&CrackAnalysis> {
        self.crack_cache.as_ref().filter(|c| c.step == self.step).map(|c| &c.analysis)
    }

    /// The metrics of the current state.
    pub fn metrics(&mut self) -> StepMetrics {
        let max_principal_stress_mpa = self
            .mechanics
            .as_ref()
            .map(|m| m.max_principal_stress().into_iter().fold(f64::NEG_INFINITY, f64::max) * units::MPA_PER_PA);
        let max_axial_stress_mpa = self
            .mechanics
            .as_ref()
            .map(|m| m.stress_zz().iter().copied().fold(f64::NEG_INFINITY, f64::max) * units::MPA_PER_PA);
        let axial_crack_share = match (self.fracture.as_ref(), self.mechanics.as_ref()) {
            (Some(f), Some(m)) if m.plane() == mechanics::Plane::GeneralizedPlaneStrain => {
                let damaged = f.tooth.iter().filter(|&&t| t > 0).count();
                (damaged > 0).then(|| f.axial_first as f64 / damaged as f64)
            }
            _ => None,
        };
        let ages = self.config.effects.contains(Effect::Ageing);
        let n_real = self.particles.n_real as f64;
        let failed = self.mechanics.as_ref().map(|m| m.intact().iter().filter(|&&ok| !ok).count());
        let cracks = self.cracks();
        let failed_fraction = cracks.and(failed).map(|f| f as f64 / n_real);
        let crack_count = cracks.map(|c| c.count);
        let crack_length_mm = cracks.map(|c| c.total_length_m * units::MM_PER_M);
        let crack_spanning_tree_mm = cracks.map(|c| c.total_spanning_tree_m * units::MM_PER_M);
        let dominant_cracks = cracks.map(|c| c.dominant);
        let damaged_fraction = self
            .fracture
            .as_ref()
            .and(self.mechanics.as_ref())
            .map(|m| m.stiffness().iter().filter(|&&s| s < 1.0).count() as f64 / n_real);
        let dissipated_energy_j_per_m = self.dissipated_energy_j_per_m();
        let cracked_fraction = self.fracture.as_ref().and(self.mechanics.as_ref()).map(|m| {
            let cracked = match self.config.fracture.model {
                CrackModel::Strength => m.intact().iter().filter(|&&ok| !ok).count(),
                CrackModel::CrackBand => m.stiffness().iter().filter(|&&s| s == 0.0).count(),
            };
            cracked as f64 / n_real
        });
        let shape = self.crack_shape();
        let um = |m: f64| m * 1e6;
        let h = self.humidity();
        let (lo, hi) = h.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let sum: f64 = h.iter().sum();
        StepMetrics {
            step: self.step,
            sim_time_s: self.time_s,
            mean_humidity: sum / h.len() as f64,
            environment_humidity: self.diffusion.as_ref().map(|_| self.environment_humidity()),
            total_moisture_m2: sum * self.particles.volume(),
            min_humidity: lo,
            max_humidity: hi,
            failed_fraction,
            crack_count,
            crack_length_mm,
            crack_spanning_tree_mm,
            dominant_cracks,
            max_principal_stress_mpa,
            max_axial_stress_mpa,
            axial_crack_share,
            youngs_factor: ages.then(|| self.config.ageing.youngs_factor(self.config.ageing.age_days(self.time_s))),
            strength_factor: ages.then(|| self.strength_factor(self.time_s)),
            modulus_factor: self
                .mechanics
                .as_ref()
                .filter(|_| ages || self.config.effects.contains(Effect::Creep))
                .map(|m| m.modulus_factor()),
            damaged_fraction,
            dissipated_energy_j_per_m,
            cracked_fraction,
            crack_width_mean_um: shape.as_ref().map(|s| um(s.width_mean_m)),
            crack_width_max_um: shape.as_ref().map(|s| um(s.width_max_m)),
            radial_surface_share: shape
                .as_ref()
                .filter(|s| s.surface_cracks > 0)
                .map(|s| s.radial_surface_cracks as f64 / s.surface_cracks as f64),
            lattice_axis_share: shape
                .as_ref()
                .filter(|s| s.orientation_m.iter().sum::<f64>() > 0.0)
                .map(|s| s.on_lattice_axes),
            equilibria: self.mechanics.as_ref().map(|_| self.last_equilibria.len()),
            mechanics_iterations: self
                .mechanics
                .as_ref()
                .map(|_| self.last_equilibria.iter().map(|e| e.iterations).sum()),
            worst_residual: self
                .mechanics
                .as_ref()
                .map(|_| self.last_equilibria.iter().map(|e| e.relative_residual).fold(0.0, f64::max)),
        }
    }

    /// Number of particles of each phase, in `Phase::ALL` order.
    pub fn phase_counts(&self) -> [usize; 3] {
        let mut c = [0; 3];
        for p in self.phases() {
            c[p.index()] += 1;
        }
        c
    }

    /// One step to at most `t_end`.
    pub fn step(&mut self) -> Result<Option<StepReport>, StepError> {
        if self.is_finished() {
            return Ok(None);
        }
        let t_end = self.config.t_end_s;
        self.step_towards(t_end).map(Some)
    }

    /// Steps until exactly `t` (s), trimming the last step; `t` is capped at the end time.
    pub fn advance_to(&mut self, t: f64) -> Result<(), StepError> {
        let t = t.min(self.config.t_end_s);
        while self.time_s < t * (1.0 - 1e-12) {
            self.step_towards(t)?;
        }
        Ok(())
    }

    fn step_towards(&mut self, target: f64) -> Result<StepReport, StepError> {
        // A step ends where the environment jumps or bends, and resolves a tide.
        let target = match self.diffusion.as_ref().and(self.environment.next_change_after(self.time_s)) {
            Some(change) => target.min(change),
            None => target,
        };
        let mut nominal = self.nominal_dt;
        if let Some(period) = self.environment.period_s() {
            nominal = nominal.min(period / self.config.time.steps_per_period.max(1) as f64);
        }
        let remaining = target - self.time_s;
        let mut dt = nominal.min(remaining);
        // Do not leave a sliver of a step behind.
        if remaining - dt < 1e-9 * target.max(1.0) {
            dt = remaining;
        }
        let mut diffusion_report = None;
        if let Some(d) = self.diffusion.as_mut() {
            let t0 = Instant::now();
            let surface = SurfaceHumidity {
                start: self.environment.humidity_at(self.time_s, Side::After),
                end: self.environment.humidity_at(self.time_s + dt, Side::Before),
            };
            let report = d.step(&mut self.humidity, dt, surface)?;
            self.timings.diffusion += t0.elapsed();
            self.counts.diffusion_steps += 1;
            self.counts.cg_iterations += report.cg_iterations as u64;
            self.counts.humidity_solves += report.picard_iterations as u64;
            if !report.picard_converged {
                self.warnings.push(format!(
                    "step {}: the humidity-dependent diffusivity did not settle in {} Picard iterations \
                     (numerics.picard_tolerance {:.1e})",
                    self.step + 1,
                    report.picard_iterations,
                    self.config.diffusion.picard_tolerance
                ));
            }
            if let Some(cg) = report.cg {
                if !cg.converged {
                    self.warnings.push(format!(
                        "step {}: humidity solve stopped after {} CG iterations at residual {:.3e} (tolerance {:.1e})",
                        self.step + 1,
                        cg.iterations,
                        cg.residual,
                        self.config.diffusion.cg_tolerance
                    ));
                }
            }
            diffusion_report = Some(report);
        }
        self.time_s =
            if (target - self.time_s - dt).abs() <= 1e-9 * target.max(1.0) { target } else { self.time_s + dt };
        self.step += 1;
        if self.config.humidity_field.is_prescribed() && self.config.effects.contains(Effect::Diffusion) {
            let c = &self.config;
            let h = match c.humidity_field {
                HumidityField::Step => c.h_boundary,
                _ => c.h0 + (c.h_boundary - c.h0) * (self.time_s / c.t_end_s).min(1.0),
            };
            self.humidity.iter_mut().for_each(|x| *x = h);
        }
        let (equilibria, newly_failed, fracture) = self.step_mechanics();
        if self.config.time.fixed_dt_s.is_none() && self.config.diffusion.integrator.is_implicit() {
            self.nominal_dt = (self.nominal_dt * self.config.time.dt_growth).min(self.config.time.dt_max_s);
        }
        Ok(StepReport {
            step: self.step,
            time_s: self.time_s,
            diffusion: diffusion_report,
            equilibria,
            newly_failed,
            fracture,
        })
    }

    /// The cement's modulus over its 28-day one for the mechanics' step from `t0_s` to `t1_s`,
    /// and the creep chain's coefficients for it (docs/model.md §5.2–5.3): the age-adjusted
    /// effective modulus E(t₀)/(1 + χ φ(t₁, t₀)); or the incremental modulus of the rate form,
    /// 1/E'' = 1/E(t_mid) + Σ_μ (1 − λ_μ) c_μ(t_mid); or E(t_mid) with ageing alone; else 1.
    fn step_law(&self, t0_s: f64, t1_s: f64) -> (f64, Option<creep::ChainStep>) {
        let c = &self.config;
        let ageing = c.effects.contains(Effect::Ageing).then_some(&c.ageing);
        let youngs_at = |age: f64| ageing.map_or(1.0, |a| a.youngs_factor(age));
        let (age0, age1) = (c.ageing.age_days(t0_s), c.ageing.age_days(t1_s));
        if c.effects.contains(Effect::Creep) && c.creep.model == CreepModel::EffectiveModulus {
            let start = c.ageing.start_age_days;
            let factor = creep::effective_modulus_factor(&c.creep.basic, c.creep.aging_coefficient, age1, start);
            return (youngs_at(start) * factor, None);
        }
        let mid = 0.5 * (age0 + age1);
        match &self.chain {
            Some(chain) => {
                let step = chain.step(age0, age1 - age0);
                let compliance = 1.0 / youngs_at(mid) + step.instant.iter().sum::<f64>();
                (1.0 / compliance, Some(step))
            }
            None => (youngs_at(mid), None),
        }
    }

    /// The cement's tensile strength over its 28-day one at `t_s`, with `ageing` (else 1).
    fn strength_factor(&self, t_s: f64) -> f64 {
        let c = &self.config;
        if c.effects.contains(Effect::Ageing) {
            c.ageing.strength_factor(c.ageing.age_days(t_s))
        } else {
            1.0
        }
    }

    /// Quasi-static mechanics after a humidity change (docs/model.md §6): re-solve if the shrinkage
    /// strain moved by more than its tolerance, then, with `cracking`, fail over-stressed
    /// particles and re-solve until none fails (or the round budget is spent, a warning).
    fn step_mechanics(&mut self) -> (Vec<SolveReport>, usize, FractureStep) {
        let (modulus_factor, chain_step) = self.step_law(self.mechanics_time_s, self.time_s);
        let strength_factor = self.strength_factor(self.time_s);
        self.mechanics_time_s = self.time_s;
        let Some(m) = self.mechanics.as_mut() else { return (Vec::new(), 0, FractureStep::default()) };
        let t_begin = Instant::now();
        m.begin_step(modulus_factor, chain_step);
        if m.has_history() {
            self.counts.history_steps += 1;
        }
        self.timings.mechanics += t_begin.elapsed();
        let mut fracture_step = FractureStep::default();
        let mut reports = Vec::new();
        let t0 = Instant::now();
        // Wetting takes back only the reversible share of the shrinkage (docs/model.md §5).
        let phi = self.config.irreversible_shrinkage;
        let n_real = self.particles.n_real;
        let shrinkage_humidity: Vec<f64> = self.humidity[..n_real]
            .iter()
            .zip(self.lowest_humidity.iter_mut())
            .map(|(&h, low)| {
                *low = low.min(h);
                (1.0 - phi) * h + phi * *low
            })
            .collect();
        let change = m.set_humidity(&shrinkage_humidity, self.config.h0);
        let mut warnings = Vec::new();
        let step = self.step;
        let record = |r: SolveReport, what: &str, warnings: &mut Vec<String>, counts: &mut StageCounts| {
            counts.mechanics_solves += 1;
            counts.mechanics_iterations += r.iterations as u64;
            counts.axial_corrections += r.axial_corrections as u64;
            if !r.converged {
                warnings.push(format!(
                    "step {step}: equilibrium {what} not reached after {} iterations (relative residual {:.2e})",
                    r.iterations, r.relative_residual
                ));
            }
        };
        if m.needs_solve(change) {
            let r = m.solve_step(change);
            record(r, "after the humidity change", &mut warnings, &mut self.counts);
            reports.push(r);
        }
        self.timings.mechanics += t0.elapsed();
        let mut newly_failed = 0;
        if self.config.effects.contains(Effect::Cracking) {
            let mut rounds = 0;
            let cap = self.config.mechanics.round_iterations;
            // Whether the stresses come from a full solve (then an empty round ends the step).
            let mut exact = true;
            loop {
                let t1 = Instant::now();
                self.counts.failure_checks += 1;
                let mut principal = m.max_principal_stress();
                if strength_factor != 1.0 {
                    // The strength ages (docs/model.md §5.2): the saw-tooth's strengths are the
                    // 28-day ones, so the stress is measured against them scaled.
                    principal.iter_mut().for_each(|p| *p /= strength_factor);
                }
                // A cell's particles read its mean stress (docs/model.md §7.12).
                let cell_stress: Vec<CellStress> = match self.fracture.as_ref().and_then(|f| f.cells.as_ref()) {
                    Some(cells) => {
                        let cs = cells.read(m);
                        for (i, p) in principal.iter_mut().enumerate().take(n_real) {
                            if let Some(c) = cells.cell_of(i) {
                                *p = cs[c].sigma1_pa / strength_factor;
                            }
                        }
                        cs
                    }
                    None => Vec::new(),
                };
                let positions = (&self.particles.x[..], &self.particles.y[..]);
                let mut failing =
                    failure::select(&principal, m.intact(), &self.strength_pa, positions, &self.config.failure);
                // A softening particle that the cracks around it have cut off (it has no
                // gradient left) can carry nothing more: it has cracked through.
                let fracture = self.fracture.as_ref().expect("cracking builds the fracture state");
                let released: Vec<usize> = if self.config.fracture.model == CrackModel::CrackBand {
                    let detached = m.detached();
                    (0..detached.len())
                        .filter(|&i| detached[i] && fracture.tooth[i] > 0 && self.strength_pa[i].is_some())
                        .collect()
                } else {
                    Vec::new()
                };
                failing.retain(|i| !released.contains(i));
                self.timings.failure += t1.elapsed();
                let failing_count = failing.len() + released.len();
                if failing_count == 0 {
                    if exact {
                        break;
                    }
                    // The capped solves found nothing more: confirm with a full solve.
                    let t2 = Instant::now();
                    let r = m.solve();
                    self.timings.mechanics += t2.elapsed();
                    record(r, "after failures", &mut warnings, &mut self.counts);
                    reports.push(r);
                    exact = true;
                    continue;
                }
                if rounds == self.config.failure.max_rounds {
                    warnings.push(format!(
                        "step {step}: {} rounds of failure did not settle ({} particles still over-stressed); continuing",
                        rounds, failing_count
                    ));
                    break;
                }
                rounds += 1;
                let t2 = Instant::now();
                let fracture = self.fracture.as_mut().expect("cracking builds the fracture state");
                let volume = self.particles.dx * self.particles.dx;
                if rounds == 1 {
                    let peak = failing.iter().map(|&i| principal[i] * strength_factor).reduce(f64::max);
                    fracture_step.first_round_peak_pa = peak;
                }
                fracture_step.events += failing_count;
                let mut changes = Vec::with_capacity(failing_count);
                for &i in &released {
                    let law = &fracture.laws[fracture.law_of[i].expect("only breakable particles soften") as usize];
                    let k = fracture.tooth[i] as usize;
                    // Breakable particles are cement: their modulus and strength age and creep
                    // (docs/model.md §5.2), and each tooth's energy goes as f_t²/E.
                    let youngs = modulus_factor * self.materials[i].youngs_modulus_pa;
                    fracture.energy.dissipate(
                        i,
                        law.remaining_energy_density(k, youngs) * strength_factor.powi(2),
                        volume,
                    );
                    fracture.tooth[i] = law.teeth() as u16;
                    self.strength_pa[i] = None;
                    changes.push((i, 0.0));
                    newly_failed += 1;
                }
                for &i in &failing {
                    let k = fracture.tooth[i] as usize;
                    if let Some(c) = fracture.cells.as_ref().and_then(|cells| cells.cell_of(i)) {
                        // A cell's first crack sets its band's width across the crack.
                        if fracture.cell_law[c].is_none() {
                            let normal = cell_stress[c].normal;
                            let h = fracture.cell_band_m(c, normal, &self.particles);
                            let base = &fracture.laws[fracture.law_of[i].expect("breakable") as usize];
                            let law = self
                                .config
                                .fracture
                                .band_law(&self.materials[i], base.strength_pa[0], h)
                                .expect("no cell is wider than the band checked at setup");
                            fracture.laws.push(law);
                            fracture.cell_width_m[c] = h;
                            fracture.cell_normal[c] = normal;
                            fracture.cell_law[c] =
                                Some(u32::try_from(fracture.laws.len() - 1).expect("fewer than 2³² laws"));
                            let materials = &self.materials;
                            fracture.widen_touching(
                                c,
                                &self.particles,
                                &self.config.fracture,
                                materials,
                                &mut self.strength_pa,
                            );
                        }
                        fracture.law_of[i] = fracture.cell_law[c];
                    }
                    let law = &fracture.laws[fracture.law_of[i].expect("only breakable particles fail") as usize];
                    let youngs = modulus_factor * self.materials[i].youngs_modulus_pa;
                    let sigma1 = principal[i] * strength_factor;
                    if k == 0 && m.axial_governs(i) {
                        fracture.axial_first += 1;
                    }
                    fracture.energy.dissipate(i, law.drop_energy_density(k, sigma1, youngs), volume);
                    fracture.tooth[i] += 1;
                    self.strength_pa[i] = law.strength_pa.get(k + 1).copied();
                    changes.push((i, law.stiffness[k + 1]));
                    if k + 1 == law.teeth() {
                        newly_failed += 1;
                    }
                }
                m.set_stiffness(&changes);
                let r = if cap > 0 { m.solve_capped(cap) } else { m.solve() };
                self.timings.mechanics += t2.elapsed();
                exact = cap == 0 || r.converged;
                if cap == 0 {
                    record(r, "after failures", &mut warnings, &mut self.counts);
                } else {
                    // An inexact round is expected to stop short; only count its work.
                    self.counts.mechanics_solves += 1;
                    self.counts.mechanics_iterations += r.iterations as u64;
                    self.counts.axial_corrections += r.axial_corrections as u64;
                }
                reports.push(r);
            }
        }
        let t_end = Instant::now();
        m.end_step();
        self.counts.modulus_updates = m.modulus_updates();
        self.timings.mechanics += t_end.elapsed();
        self.warnings.extend(warnings);
        self.last_equilibria = reports.clone();
        (reports, newly_failed, fracture_step)
    }
}

/// Which real particles of a strip are in its grips (its end columns and every particle within
/// `grip_m` of them).
fn strip_grips(particles: &ParticleSet, strip: &StripConfig) -> Vec<bool> {
    let n = particles.n_real;
    let end = particles.x[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (0..n).map(|i| strip.grips(particles.x[i], end)).collect()
}

/// The displacement components the grips hold: u_x = 0 on every grip particle, u_y = 0 on the
/// one grip particle of the left end nearest the axis (it removes the lateral translation
/// without restraining the lateral shrinkage).
fn held_components(particles: &ParticleSet, grips: &[bool]) -> Vec<[bool; 2]> {
    let n = grips.len();
    let mut fixed: Vec<[bool; 2]> = grips.iter().map(|&g| [g, false]).collect();
    let pin = (0..n).filter(|&i| grips[i] && particles.x[i] < 0.0).min_by(|&a, &b| {
        let key = |i: usize| (particles.y[i].abs(), particles.x[i]);
        key(a).partial_cmp(&key(b)).expect("finite positions")
    });
    if let Some(i) = pin {
        fixed[i][1] = true;
    }
    fixed
}

/// The saw-tooth laws of a scene's breakable particles: one per phase and stiffness (an ITZ
/// layer filled in part has its own), and per strength factor of a strip's weaker zone
/// (docs/model.md §7). Particles in `grips` never fail.
fn fracture_state(
    config: &SimulationConfig,
    particles: &ParticleSet,
    phases: &[Phase],
    materials: &[PhaseMaterial],
    grips: Option<&[bool]>,
) -> Result<FractureState, SetupError> {
    let n = particles.n_real;
    let scatter = config.fracture.scatter.factors(&particles.x[..n], &particles.y[..n], config.meso.seed ^ FLAW_STREAM);
    let mut keys: HashMap<(Phase, u64, u64), usize> = HashMap::new();
    let mut laws = Vec::new();
    let mut law_of = Vec::with_capacity(n);
    // The cells of §7.12 join particles of one phase and stiffness, whatever their strength.
    let mut groups: HashMap<(Phase, u64), u32> = HashMap::new();
    let mut group_of = Vec::with_capacity(n);
    for i in 0..n {
        let m = &materials[i];
        let gripped = grips.is_some_and(|g| g[i]);
        let (Some(ft), false) = (m.tensile_strength_pa, gripped) else {
            law_of.push(None);
            group_of.push(None);
            continue;
        };
        let next = groups.len() as u32;
        group_of.push(Some(*groups.entry((phases[i], m.youngs_modulus_pa.to_bits())).or_insert(next)));
        let shape_factor = match config.shape {
            Shape::Strip(s) => s.strength_factor(particles.x[i]),
            Shape::Disk | Shape::Ring { .. } => 1.0,
        };
        let factor = if scatter[i] == 1.0 {
            shape_factor
        } else {
            shape_factor * (scatter[i] / SCATTER_STEP).round() * SCATTER_STEP
        };
        let key = (phases[i], factor.to_bits(), m.youngs_modulus_pa.to_bits());
        let index = match keys.get(&key) {
            Some(&k) => k,
            None => {
                let ft = ft * factor;
                laws.push(match config.fracture.model {
                    CrackModel::Strength => SawTooth::strength(ft),
                    CrackModel::CrackBand => config
                        .fracture
                        .band_law(m, ft, config.dx_m)
                        .map_err(|source| SetupError::Softening { phase: phases[i].name(), source })?,
                });
                keys.insert(key, laws.len() - 1);
                laws.len() - 1
            }
        };
        law_of.push(Some(u32::try_from(index).expect("fewer than 2³² softening laws")));
    }
    let cells = match (config.fracture.model, config.fracture.band) {
        (CrackModel::CrackBand, Band::Cells(band)) => Some(BandCells::new(
            &particles.x[..n],
            &particles.y[..n],
            &group_of,
            band,
            config.dx_m,
            config.meso.seed ^ CELL_STREAM,
        )),
        _ => None,
    };
    if let Some(cells) = &cells {
        // Until it cracks a cell holds the mean strength of its particles: a law whose first
        // tooth's strength alone is read, built for the widest band a cell can have (every
        // point lies within one spacing of its centre) so that a snap-back is refused here.
        let widest_m = cells.band().widest_m(config.dx_m);
        // Cells of one phase, stiffness and mean strength share their law.
        let mut shared: HashMap<(u32, u64), u32> = HashMap::new();
        for c in 0..cells.cells() {
            let members = cells.members(c);
            let ft = members
                .iter()
                .map(|&i| laws[law_of[i as usize].expect("breakable") as usize].strength_pa[0])
                .sum::<f64>()
                / members.len() as f64;
            let first = members[0] as usize;
            let key = (group_of[first].expect("breakable"), ft.to_bits());
            let law = match shared.get(&key) {
                Some(&law) => law,
                None => {
                    laws.push(
                        config
                            .fracture
                            .band_law(&materials[first], ft, widest_m)
                            .map_err(|source| SetupError::Softening { phase: phases[first].name(), source })?,
                    );
                    let law = u32::try_from(laws.len() - 1).expect("fewer than 2³² softening laws");
                    shared.insert(key, law);
                    law
                }
            };
            for &i in members {
                law_of[i as usize] = Some(law);
            }
        }
    }
    let cell_law = vec![None; cells.as_ref().map_or(0, BandCells::cells)];
    let cell_width_m = vec![0.0; cell_law.len()];
    let cell_normal = vec![[1.0, 0.0]; cell_law.len()];
    Ok(FractureState {
        laws,
        law_of,
        tooth: vec![0; n],
        energy: EnergyBook { total_j_per_m: 0.0, per_particle_j_per_m3: vec![0.0; n] },
        axial_first: 0,
        cells,
        cell_law,
        cell_width_m,
        cell_normal,
    })
}
