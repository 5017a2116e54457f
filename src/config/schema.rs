//! The preset schema: one typed section per TOML table, each with its `Default` — the single
//! source of every default (docs/model.md §13). Sections deserialise with
//! `deny_unknown_fields`; the allowed range and meaning of every key are in [`super::keys`].

use serde::{Deserialize, Serialize};

use crate::solver::band_cells::CellWidth;
use crate::solver::creep::CreepModel;
use crate::solver::diffusion::{BoundaryTreatment, DiffusionOperator, Integrator};
use crate::solver::fracture::{CrackModel, Softening};
use crate::solver::kernel::KernelKind;
use crate::solver::mechanics::{CoarseSpace, InterfaceStrain, MechanicsSolverKind, Plane, StepStart};
use crate::solver::meso::InclusionSurface;
use crate::solver::{CoreContact, Effect, HumidityField};

/// A whole preset after inheritance and `--set` overrides: every key typed, defaults filled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// What this preset varies (never inherited).
    pub description: String,
    /// The preset this one extends (a name beside it, or a path).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inherits: Option<String>,
    /// The physics to compute (docs/model.md §8).
    pub effects: Vec<Effect>,
    /// Seed of the meso-structure's random stream.
    pub seed: u64,
    pub geometry: Geometry,
    pub strip: Strip,
    pub ring: Ring,
    pub aggregates: Aggregates,
    pub drying: Drying,
    pub environment: EnvironmentKeys,
    pub record: Record,
    pub materials: MaterialKeys,
    pub numerics: Numerics,
    pub mechanics: MechanicsKeys,
    pub cracks: Cracks,
    pub creep: CreepKeys,
    pub ageing: AgeingKeys,
}

impl Scene {
    /// Every key with its value, by dotted path (optional keys that are unset left out).
    pub fn values(&self) -> std::collections::BTreeMap<String, toml::Value> {
        let mut leaves = Vec::new();
        if let Ok(toml::Value::Table(t)) = toml::Value::try_from(self) {
            super::validate::flatten("", &t, &mut leaves);
        }
        leaves.into_iter().collect()
    }
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            description: String::new(),
            inherits: None,
            effects: vec![Effect::Diffusion],
            seed: 1,
            geometry: Geometry::default(),
            environment: EnvironmentKeys::default(),
            strip: Strip::default(),
            ring: Ring::default(),
            aggregates: Aggregates::default(),
            drying: Drying::default(),
            record: Record::default(),
            materials: MaterialKeys::default(),
            numerics: Numerics::default(),
            mechanics: MechanicsKeys::default(),
            cracks: Cracks::default(),
            creep: CreepKeys::default(),
            ageing: AgeingKeys::default(),
        }
    }
}

/// The body of a scene (docs/model.md §1, §7.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// The seed's disk, `geometry.diameter_mm` across.
    Disk,
    /// A strip gripped at both ends, sized by `[strip]`.
    Strip,
    /// The restrained ring of ASTM C1581 in cross-section, its core sized by `[ring]`.
    Ring,
}

/// `[geometry]`: the body and its particle lattice (docs/model.md §1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Geometry {
    pub shape: ShapeKind,
    pub diameter_mm: f64,
    pub dx_mm: f64,
    pub h_over_dx: f64,
    pub lattice_angle_deg: f64,
    pub jitter: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        // The seed's 100 mm disk at 0.5 mm spacing (31,417 particles); h = 1.3 dx assumed.
        // The lattice along x and y, as the seed's.
        Geometry {
            shape: ShapeKind::Disk,
            diameter_mm: 100.0,
            dx_mm: 0.5,
            h_over_dx: 1.3,
            lattice_angle_deg: 0.0,
            jitter: 0.0,
        }
    }
}

/// `[strip]`: the gripped strip of `geometry.shape = "strip"` (docs/model.md §7.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Strip {
    pub length_mm: f64,
    pub width_mm: f64,
    pub grip_mm: f64,
    pub weak_zone_mm: f64,
    pub weak_strength_ratio: f64,
}

impl Default for Strip {
    fn default() -> Self {
        // 50 × 10 mm held at its end columns; 10 % weaker at mid-length, recovering over 1 mm
        // each side.
        Strip { length_mm: 50.0, width_mm: 10.0, grip_mm: 0.0, weak_zone_mm: 1.0, weak_strength_ratio: 0.9 }
    }
}

/// `[ring]`: the core of `geometry.shape = "ring"` (docs/model.md §7.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ring {
    pub core_diameter_mm: f64,
    pub core_surface: InclusionSurface,
    pub core_contact: CoreContact,
}

impl Default for Ring {
    fn default() -> Self {
        // A 60 mm core in the 100 mm disk: a mortar annulus 20 mm thick. The core's surface
        // where its circle is, not on the lattice's staircase (docs/model.md §2, §7.5).
        Ring { core_diameter_mm: 60.0, core_surface: InclusionSurface::CutCells, core_contact: CoreContact::Bonded }
    }
}

/// `[aggregates]`: take-and-place (docs/model.md §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Aggregates {
    pub pa: f64,
    pub d_min_mm: f64,
    pub d_max_mm: f64,
    pub max_attempts: u64,
}

impl Default for Aggregates {
    fn default() -> Self {
        Aggregates { pa: 0.3, d_min_mm: 2.0, d_max_mm: 20.0, max_attempts: 2_000_000 }
    }
}

/// `[drying]`: humidity and shrinkage (docs/model.md §4–5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Drying {
    pub field: HumidityField,
    pub h0: f64,
    pub h_boundary: f64,
    pub t_end_days: f64,
    pub dh_m2_per_s: f64,
    pub alpha: f64,
    /// Moisture exchange through the surface, f in −D ∂h/∂n = f (h − h_env) (unset: the
    /// surface holds the environment's humidity, the seed's; docs/model.md §4.1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_factor_m_per_s: Option<f64>,
    pub diffusivity_model: DiffusivityKind,
    /// Bažant–Najjar's α₀, h_c and n (CEB-FIP Model Code 1990: 0.05, 0.80, 15; docs/model.md §4.3).
    pub diffusivity_alpha0: f64,
    pub diffusivity_h_c: f64,
    pub diffusivity_n: f64,
    /// Share of the drying shrinkage that wetting does not take back (docs/model.md §5).
    pub irreversible_fraction: f64,
    /// D while a particle wets over D while it dries (docs/model.md §4.3).
    pub wetting_diffusivity_ratio: f64,
    /// Age of the concrete when drying starts (days): the loading age of creep and the start
    /// of ageing (docs/model.md §5.2–5.3).
    pub start_age_days: f64,
}

/// `drying.diffusivity_model`: how D depends on humidity (docs/model.md §4.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiffusivityKind {
    Constant,
    BazantNajjar,
}

impl Default for Drying {
    fn default() -> Self {
        Drying {
            field: HumidityField::Diffusion,
            h0: 1.0,
            h_boundary: 0.45,
            t_end_days: 28.0,
            dh_m2_per_s: 4e-10,
            alpha: 2e-4,
            surface_factor_m_per_s: None,
            diffusivity_model: DiffusivityKind::Constant,
            diffusivity_alpha0: 0.05,
            diffusivity_h_c: 0.80,
            diffusivity_n: 15.0,
            // Neville (Properties of Concrete, 5th ed., §9.10): 30–60 % of the first drying
            // shrinkage does not come back on rewetting; 0.4 assumed (docs/model.md §5).
            irreversible_fraction: 0.4,
            // No hysteresis: this concrete has no measured ratio (docs/model.md §4.3).
            wetting_diffusivity_ratio: 1.0,
            // The seed does not say how long its disks cured; seven days of moist curing is
            // common practice (assumed; docs/model.md §5.2).
            start_age_days: 7.0,
        }
    }
}

/// `[creep]`: how the cement phases creep, with the `creep` effect (docs/model.md §5.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CreepKeys {
    pub model: CreepModel,
    /// Mean compressive strength f_cm of Model Code 2010's basic creep (MPa).
    pub fcm_mpa: f64,
    /// χ of the age-adjusted effective modulus.
    pub aging_coefficient: f64,
    /// The Kelvin chain's retardation times (days).
    pub retardation_times_days: Vec<f64>,
}

impl Default for CreepKeys {
    fn default() -> Self {
        CreepKeys {
            model: CreepModel::KelvinChain,
            // A C30/37 concrete's f_cm (MC2010 Table 5.1-2); the seed gives no compressive
            // strength (assumed).
            fcm_mpa: 38.0,
            // Trost–Bažant's usual χ for long-term loads (Bažant 1972).
            aging_coefficient: 0.8,
            // One unit per decade (Bažant's practice), from 15 minutes to three years.
            retardation_times_days: vec![0.01, 0.1, 1.0, 10.0, 100.0, 1000.0],
        }
    }
}

/// `[ageing]`: how stiffness and strength grow, with the `ageing` effect (docs/model.md §5.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgeingKeys {
    /// The cement's coefficient s of β_cc(t) = exp(s (1 − √(28/t))).
    pub cement_s: f64,
}

impl Default for AgeingKeys {
    fn default() -> Self {
        // Normal-hardening cement (MC2010 Table 5.1-9: 32.5 R, 42.5 N).
        AgeingKeys { cement_s: 0.25 }
    }
}

/// `[environment]`: the humidity at the body's surface over time (docs/model.md §4.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentKeys {
    pub kind: EnvironmentKind,
    /// `constant`: the humidity (unset: `drying.h_boundary`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub humidity: Option<f64>,
    /// `tidal`: the period (h), the wetted share of it, the humidity when wet and when dry, and
    /// the phase (a share of the period) at t = 0.
    pub period_h: f64,
    pub wet_fraction: f64,
    pub humidity_wet: f64,
    pub humidity_dry: f64,
    pub phase: f64,
    /// Under a tide, no step is longer than its period over this.
    pub steps_per_period: u64,
    /// `table`: a CSV of `time_days,humidity` beside the preset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

/// `environment.kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvironmentKind {
    Constant,
    Tidal,
    Table,
}

impl Default for EnvironmentKeys {
    fn default() -> Self {
        EnvironmentKeys {
            kind: EnvironmentKind::Constant,
            humidity: None,
            // The principal lunar semidiurnal tide M2.
            period_h: crate::solver::environment::SEMIDIURNAL_PERIOD_S / 3600.0,
            // The splash zone: wet for half of each tide (assumed).
            wet_fraction: 0.5,
            // Water on the surface, then sea air (SPEC §17; sea air 0.75 assumed).
            humidity_wet: 1.0,
            humidity_dry: 0.75,
            phase: 0.0,
            // 48 steps a tide: 15.5 min (the accuracy study's tidal case, README).
            steps_per_period: 48,
            file: None,
        }
    }
}

/// `[record]`: how often a run sends its state to the outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Record {
    pub every: u64,
}

impl Default for Record {
    fn default() -> Self {
        Record { every: 1 }
    }
}

/// `[materials]`: per-phase properties (docs/model.md §3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialKeys {
    pub mortar: MortarKeys,
    pub itz: ItzKeys,
    pub aggregate: AggregateKeys,
}

/// `[materials.mortar]`: the reference phase (its diffusivity is Dh itself).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MortarKeys {
    pub e_gpa: f64,
    pub nu: f64,
    pub strength_mpa: f64,
    pub density_kg_m3: f64,
    pub gf_n_per_m: f64,
}

impl Default for MortarKeys {
    fn default() -> Self {
        // G_f: mortar's fracture energy is 30–60 N/m; 40 N/m assumed (docs/model.md §7.1).
        MortarKeys { e_gpa: 28.0, nu: 0.2, strength_mpa: 2.0, density_kg_m3: 2200.0, gf_n_per_m: 40.0 }
    }
}

/// `[materials.itz]`: the interface transition zone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ItzKeys {
    pub e_gpa: f64,
    pub nu: f64,
    pub strength_mpa: f64,
    pub density_kg_m3: f64,
    pub diffusivity_ratio: f64,
    pub gf_n_per_m: f64,
    pub thickness_mm: f64,
}

impl Default for ItzKeys {
    fn default() -> Self {
        // G_f: 0.3–0.5 of mortar's for the weaker interface; half of it assumed (docs/model.md §7.1).
        // Thickness: the seed's one particle layer at its 0.5 mm spacing (measured ITZs are
        // 10–50 µm; the seed's layer is a coarse stand-in, docs/model.md §2).
        ItzKeys {
            thickness_mm: 0.5,
            e_gpa: 24.0,
            nu: 0.2,
            strength_mpa: 1.0,
            density_kg_m3: 2100.0,
            diffusivity_ratio: 2.0,
            gf_n_per_m: 20.0,
        }
    }
}

/// `[materials.aggregate]`: never fails and does not shrink.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AggregateKeys {
    pub e_gpa: f64,
    pub nu: f64,
    pub density_kg_m3: f64,
    pub diffusivity_ratio: f64,
}

impl Default for AggregateKeys {
    fn default() -> Self {
        AggregateKeys { e_gpa: 72.0, nu: 0.2, density_kg_m3: 2650.0, diffusivity_ratio: 0.01 }
    }
}

/// `[numerics]`: kernel, humidity operator, boundary, integrator and time steps (§1, §4, §11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Numerics {
    pub kernel: KernelKind,
    pub kernel_correction: bool,
    pub diffusion_operator: DiffusionOperator,
    pub boundary: BoundaryTreatment,
    pub integrator: Integrator,
    /// A fixed step instead of the ramp (unset by default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<f64>,
    pub dt_initial_s: f64,
    pub dt_growth: f64,
    pub dt_max_s: f64,
    pub cg_tolerance: f64,
    pub cg_max_iterations: u64,
    /// A humidity-dependent diffusivity's Picard iteration: the largest change of h between
    /// iterates, and the iterate cap.
    pub picard_tolerance: f64,
    pub picard_max_iterations: u64,
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            kernel: KernelKind::WendlandC2,
            kernel_correction: true,
            diffusion_operator: DiffusionOperator::SinglePass,
            boundary: BoundaryTreatment::GhostWall,
            integrator: Integrator::CrankNicolson,
            dt_s: None,
            dt_initial_s: 60.0,
            dt_growth: 1.1,
            dt_max_s: crate::solver::units::SECONDS_PER_DAY,
            cg_tolerance: 1e-8,
            cg_max_iterations: 20_000,
            picard_tolerance: 1e-6,
            picard_max_iterations: 50,
        }
    }
}

/// `[mechanics]`: the quasi-static solver (docs/model.md §5–6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MechanicsKeys {
    pub solver: MechanicsSolverKind,
    pub plane: Plane,
    pub tolerance: f64,
    pub max_iterations: u64,
    pub coarse_blocks: u64,
    pub coarse_space: CoarseSpace,
    pub step_start: StepStart,
    pub hourglass: f64,
    pub interface_strain: InterfaceStrain,
    pub round_iterations: u64,
    pub strain_tolerance: f64,
    pub viscosity_alpha: f64,
    pub viscosity_beta: f64,
    pub artificial_stress: f64,
    pub artificial_stress_exponent: u32,
}

impl Default for MechanicsKeys {
    fn default() -> Self {
        MechanicsKeys {
            solver: MechanicsSolverKind::TotalLagrangianCg,
            // The seed's plane strain; a long pile's slice is generalised plane strain
            // (docs/model.md §6.1, README "Along the pile's axis").
            plane: Plane::PlaneStrain,
            // Where D1's cracks stop depending on the solver's path: at 10⁻⁴ a change of
            // preconditioner moved its skeleton by 4 % (docs/model.md §6).
            tolerance: 1e-5,
            max_iterations: 50_000,
            coarse_blocks: 32,
            coarse_space: CoarseSpace::CrackAware,
            step_start: StepStart::Extrapolated,
            hourglass: 1.0,
            interface_strain: InterfaceStrain::OwnSide,
            round_iterations: 0,
            strain_tolerance: 5e-7,
            viscosity_alpha: 1.0,
            viscosity_beta: 0.0,
            artificial_stress: 0.3,
            artificial_stress_exponent: 4,
        }
    }
}

/// `[cracks]`: failure rounds and crack counting (docs/model.md §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Cracks {
    pub model: CrackModel,
    pub teeth: u64,
    pub softening: Softening,
    /// The largest share of its stress a particle loses in one drop before its last
    /// (docs/model.md §7.10): 1, the teeth of the cubic spacing only.
    pub max_tooth_drop: f64,
    pub failure_band: f64,
    /// The band is taken about the most critical over-stressed particle within this distance
    /// (mm; docs/model.md §7): unset, the whole scene.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure_radius_mm: Option<f64>,
    /// The crack band's damage is shared by cells of a random tessellation whose centres are
    /// at least this far apart (mm; docs/model.md §7.12): unset, every particle is its own band.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band_cell_mm: Option<f64>,
    /// How a cell of `band_cell_mm` sets its band's width (docs/model.md §7.12).
    pub band_cell_width: CellWidth,
    pub max_rounds: u64,
    pub adjacency_mm: f64,
    pub min_length_mm: f64,
    /// Under the crack band a damaged particle is part of a crack from this opening (µm;
    /// docs/model.md §7.8): 0, every damaged particle.
    pub min_opening_um: f64,
    pub dominant_length_mm: f64,
    /// Coefficient of variation of the tensile strength over the scene, and the correlation
    /// length of its random field (docs/model.md §7.7).
    pub strength_cov: f64,
    pub strength_correlation_mm: f64,
}

impl Default for Cracks {
    fn default() -> Self {
        // The crack band (issue 13): its dissipated energy changes far less with dx than the
        // seed's law's (README, "What accuracy costs"; docs/model.md §7); ten teeth per
        // softening law.
        Cracks {
            model: CrackModel::CrackBand,
            teeth: 10,
            softening: Softening::Linear,
            max_tooth_drop: crate::solver::fracture::NO_DROP_CAP,
            failure_band: 0.05,
            // One front per round, as sequentially linear analysis has it (Rots & Invernizzi
            // 2004); a radius is faster and moves D1's metrics within the seeds' spread
            // (README, "Speed").
            failure_radius_mm: None,
            // One particle a band, the crack band of Bažant & Oh on the particle lattice.
            band_cell_mm: None,
            // The spread along the crack's normal, Oliver's projected width (§7.12).
            band_cell_width: CellWidth::NormalSpread,
            max_rounds: 2_000,
            // The direct and diagonal neighbours of the seed's 0.5 mm lattice (1.5 spacings),
            // so that every scene at 0.5 mm and coarser counts its cracks as before; a finer
            // lattice no longer splits a crack zone into bands (docs/model.md §7).
            adjacency_mm: 0.75,
            // Two spacings of the seed's 0.5 mm lattice: a crack of three particles in a row.
            min_length_mm: 1.0,
            // Every damaged particle, however little it has opened (issue 13's damaged set).
            min_opening_um: 0.0,
            dominant_length_mm: 10.0,
            // Every particle at its phase's strength, as in the seed; the ring's preset draws
            // a scatter so that its flaws, not the lattice, choose where it cracks.
            strength_cov: 0.0,
            strength_correlation_mm: 5.0,
        }
    }
}
