//! The allowed range and meaning of every preset key. Types and defaults come from the typed
//! schema ([`super::schema`]); the names an enum key accepts come from the enum's own serde
//! names ([`variant_names`]), so each list exists once.

use std::fmt;

use serde::de::{self, DeserializeOwned, Visitor};
use serde::Serialize;
use toml::Value;

use super::schema::{DiffusivityKind, EnvironmentKind, ShapeKind};
use crate::solver::band_cells::CellWidth;
use crate::solver::creep::CreepModel;
use crate::solver::diffusion::{BoundaryTreatment, DiffusionOperator, Integrator};
use crate::solver::fracture::{CrackModel, Softening};
use crate::solver::kernel::KernelKind;
use crate::solver::mechanics::{CoarseSpace, InterfaceStrain, MechanicsSolverKind, Plane, StepStart};
use crate::solver::meso::InclusionSurface;
use crate::solver::{CoreContact, Effect, HumidityField};

/// What a key accepts.
#[derive(Clone, Copy, Debug)]
pub enum Range {
    /// A real number in a range; `open_*` excludes the end point.
    Real {
        min: f64,
        max: f64,
        open_min: bool,
        open_max: bool,
    },
    Integer {
        min: i64,
        max: i64,
    },
    Bool,
    /// Any string.
    Text,
    /// One of an enum's names.
    OneOf(fn() -> &'static [&'static str]),
    /// A list of distinct names of an enum.
    ListOf(fn() -> &'static [&'static str]),
    /// A list of 1 to `max_len` numbers, each above `min` and at most `max`.
    Reals {
        min: f64,
        max: f64,
        max_len: usize,
    },
}

/// One key of the schema.
#[derive(Clone, Copy, Debug)]
pub struct KeyInfo {
    /// Dotted path, e.g. `drying.dh_m2_per_s`.
    pub path: &'static str,
    pub range: Range,
    /// Optional keys have no default: absent means "not set".
    pub optional: bool,
    pub help: &'static str,
}

const fn real(min: f64, max: f64, open_min: bool, open_max: bool) -> Range {
    Range::Real { min, max, open_min, open_max }
}

const fn key(path: &'static str, range: Range, help: &'static str) -> KeyInfo {
    KeyInfo { path, range, optional: false, help }
}

const fn optional(path: &'static str, range: Range, help: &'static str) -> KeyInfo {
    KeyInfo { path, range, optional: true, help }
}

/// Every key a preset may hold (docs/model.md §13).
#[rustfmt::skip]
pub const KEYS: &[KeyInfo] = &[
    key("description", Range::Text, "what this preset varies"),
    optional("inherits", Range::Text, "preset this one extends (a name beside it, or a path)"),
    key("effects", Range::ListOf(variant_names::<Effect>), "physics to compute (docs/model.md §8)"),
    key("seed", Range::Integer { min: 0, max: i64::MAX }, "meso-structure seed"),
    key("geometry.shape", Range::OneOf(variant_names::<ShapeKind>), "the body: the seed’s disk, a gripped strip or a restrained ring (docs/model.md §7.4–7.5)"),
    key("geometry.diameter_mm", real(1.0, 10_000.0, false, false), "disk diameter (mm)"),
    key("geometry.dx_mm", real(0.01, 50.0, false, false), "particle spacing (mm)"),
    key("geometry.h_over_dx", real(1.0, 3.0, false, false), "smoothing length over spacing"),
    key("geometry.jitter", real(0.0, 0.5, false, true), "each particle moved off its lattice point by up to this fraction of dx along each axis, at random (0: the lattice; docs/model.md §1)"),
    key("geometry.lattice_angle_deg", real(0.0, 90.0, false, true), "angle of the particle lattice's axes against the scene's x and y (degrees; the disk and the aggregates stay; docs/model.md §1)"),
    key("strip.length_mm", real(0.0, 10_000.0, true, false), "strip length (mm)"),
    key("strip.width_mm", real(0.0, 10_000.0, true, false), "strip width (mm), a whole number of spacings"),
    key("strip.grip_mm", real(0.0, 10_000.0, false, false), "gripped length beyond each end column (mm; 0: the end columns only)"),
    key("strip.weak_zone_mm", real(0.0, 10_000.0, true, false), "half-width of the weaker zone at mid-length (mm)"),
    key("strip.weak_strength_ratio", real(0.0, 1.0, true, false), "strength at mid-length over the full strength"),
    key("ring.core_diameter_mm", real(0.0, 10_000.0, true, false), "diameter of the ring's core (mm)"),
    key("ring.core_surface", Range::OneOf(variant_names::<InclusionSurface>), "how the core's circle meets the lattice: its cut cells blended, or the lattice's staircase (docs/model.md §2)"),
    key("ring.core_contact", Range::OneOf(variant_names::<CoreContact>), "how the mortar holds to the core: bonded, or sliding on it (radial springs of the core's stiffness, no shear; docs/model.md §7.5)"),
    key("aggregates.pa", real(0.0, 1.0, false, true), "aggregate area fraction"),
    key("aggregates.d_min_mm", real(0.0, 1000.0, true, false), "smallest aggregate diameter (mm)"),
    key("aggregates.d_max_mm", real(0.0, 1000.0, true, false), "largest aggregate diameter (mm)"),
    key("aggregates.max_attempts", Range::Integer { min: 1, max: 1_000_000_000 }, "placement attempts before giving up"),
    key("drying.field", Range::OneOf(variant_names::<HumidityField>), "humidity: diffusion, or uniform and falling linearly in time"),
    key("drying.h0", real(0.0, 1.0, true, false), "initial relative humidity"),
    key("drying.h_boundary", real(0.0, 1.0, false, false), "boundary relative humidity"),
    key("drying.t_end_days", real(0.0, 36_500.0, true, false), "drying time (days)"),
    key("drying.dh_m2_per_s", real(0.0, 1e-6, true, false), "mortar humidity diffusivity (m²/s)"),
    key("drying.alpha", real(0.0, 0.01, false, false), "shrinkage coefficient per unit humidity"),
    optional("drying.surface_factor_m_per_s", real(0.0, 1.0, true, false), "surface moisture exchange f (m/s) in −D ∂h/∂n = f (h − h_env), 1e-8 assumed typical (sea-air.toml, tidal.toml); unset: the surface holds the environment's humidity (docs/model.md §4.1)"),
    key("drying.diffusivity_model", Range::OneOf(variant_names::<DiffusivityKind>), "diffusivity: constant per phase, or falling with humidity after Bažant & Najjar (docs/model.md §4.3)"),
    key("drying.diffusivity_alpha0", real(0.0, 1.0, true, false), "Bažant–Najjar α₀: D at low humidity over D₁"),
    key("drying.diffusivity_h_c", real(0.0, 1.0, true, true), "Bažant–Najjar h_c: the humidity where D is halfway down"),
    key("drying.diffusivity_n", real(1.0, 64.0, false, false), "Bažant–Najjar n: how sharply D falls about h_c"),
    key("drying.wetting_diffusivity_ratio", real(0.0, 1000.0, true, false), "D while a particle wets over D while it dries (1: the same; docs/model.md §4.3)"),
    key("drying.start_age_days", real(0.0, 10_000.0, true, false), "age of the concrete when drying starts (days): creep's loading age and where ageing starts (docs/model.md §5.2–5.3)"),
    key("drying.irreversible_fraction", real(0.0, 1.0, false, false), "share of the drying shrinkage that wetting does not take back (docs/model.md §5)"),
    // Environment (docs/model.md §4.2).
    key("environment.kind", Range::OneOf(variant_names::<EnvironmentKind>), "the surface's surroundings: a constant humidity, a tide, or a measured table"),
    optional("environment.humidity", real(0.0, 1.0, true, false), "constant: the environment's humidity (unset: drying.h_boundary)"),
    key("environment.period_h", real(0.0, 1e6, true, false), "tidal: the period (h; 12.42, the semidiurnal tide)"),
    key("environment.wet_fraction", real(0.0, 1.0, false, false), "tidal: the share of each period the surface is wet"),
    key("environment.humidity_wet", real(0.0, 1.0, true, false), "tidal: the humidity at the surface when wet (1: water)"),
    key("environment.humidity_dry", real(0.0, 1.0, true, false), "tidal: the humidity at the surface when dry (sea air)"),
    key("environment.phase", real(0.0, 1.0, false, true), "tidal: where in its period the tide is at t = 0 (0: the wet part begins)"),
    key("environment.steps_per_period", Range::Integer { min: 1, max: 1_000_000 }, "tidal: no step longer than the period over this"),
    optional("environment.file", Range::Text, "table: a CSV of `time_days,humidity` rows, its path relative to the preset"),
    key("record.every", Range::Integer { min: 1, max: 1_000_000_000 }, "record every N steps"),
    // Materials (docs/model.md §3).
    key("materials.mortar.e_gpa", real(0.0, 1000.0, true, false), "Young's modulus (GPa)"),
    key("materials.mortar.nu", real(0.0, 0.5, false, true), "Poisson's ratio"),
    key("materials.mortar.strength_mpa", real(0.0, 1000.0, true, false), "tensile strength (MPa)"),
    key("materials.mortar.density_kg_m3", real(0.0, 100_000.0, true, false), "density (kg/m³)"),
    key("materials.mortar.gf_n_per_m", real(0.0, 100_000.0, true, false), "fracture energy G_f of the crack band (N/m)"),
    key("materials.itz.e_gpa", real(0.0, 1000.0, true, false), "Young's modulus (GPa)"),
    key("materials.itz.nu", real(0.0, 0.5, false, true), "Poisson's ratio"),
    key("materials.itz.strength_mpa", real(0.0, 1000.0, true, false), "tensile strength (MPa)"),
    key("materials.itz.density_kg_m3", real(0.0, 100_000.0, true, false), "density (kg/m³)"),
    key("materials.itz.diffusivity_ratio", real(0.0, 1e6, true, false), "ITZ diffusivity / Dh"),
    key("materials.itz.thickness_mm", real(0.0, 1000.0, true, false), "ITZ thickness around each aggregate (mm); a layer it fills in part blends ITZ and mortar (docs/model.md §2)"),
    key("materials.itz.gf_n_per_m", real(0.0, 100_000.0, true, false), "fracture energy G_f of the crack band (N/m)"),
    key("materials.aggregate.e_gpa", real(0.0, 1000.0, true, false), "Young's modulus (GPa)"),
    key("materials.aggregate.nu", real(0.0, 0.5, false, true), "Poisson's ratio"),
    key("materials.aggregate.density_kg_m3", real(0.0, 100_000.0, true, false), "density (kg/m³)"),
    key("materials.aggregate.diffusivity_ratio", real(0.0, 1e6, true, false), "aggregate diffusivity / Dh"),
    // Numerics (docs/model.md §1, §4, §11).
    key("numerics.kernel", Range::OneOf(variant_names::<KernelKind>), "SPH kernel"),
    key("numerics.kernel_correction", Range::Bool, "renormalise operators on the lattice stencil"),
    key("numerics.diffusion_operator", Range::OneOf(variant_names::<DiffusionOperator>), "humidity operator"),
    key("numerics.boundary", Range::OneOf(variant_names::<BoundaryTreatment>), "boundary humidity treatment"),
    key("numerics.integrator", Range::OneOf(variant_names::<Integrator>), "time integrator"),
    optional("numerics.dt_s", real(0.0, 1e9, true, false), "fixed time step (s); unset: ramp (implicit) or 0.9 of the bound (explicit)"),
    key("numerics.dt_initial_s", real(0.0, 1e9, true, false), "first step of the ramp (s)"),
    key("numerics.dt_growth", real(1.0, 10.0, false, false), "ramp growth factor per step"),
    key("numerics.dt_max_s", real(0.0, 1e9, true, false), "largest ramp step (s)"),
    key("numerics.cg_tolerance", real(0.0, 1e-2, true, false), "implicit solve: ‖residual‖₂ bound"),
    key("numerics.cg_max_iterations", Range::Integer { min: 1, max: 10_000_000 }, "implicit solve: iteration cap"),
    key("numerics.picard_tolerance", real(0.0, 0.1, true, false), "humidity-dependent diffusivity: Picard stops when no h moves more than this"),
    key("numerics.picard_max_iterations", Range::Integer { min: 1, max: 10_000 }, "humidity-dependent diffusivity: Picard iterates per step at most"),
    // Mechanics (docs/model.md §5–6).
    key("mechanics.solver", Range::OneOf(variant_names::<MechanicsSolverKind>), "quasi-static solver"),
    key("mechanics.plane", Range::OneOf(variant_names::<Plane>), "plane strain (ε_zz = 0, the seed's) or generalised plane strain (a long pile's slice: zero axial force and moments; total_lagrangian_cg)"),
    key("mechanics.tolerance", real(0.0, 0.1, true, false), "equilibrium: relative residual force"),
    key("mechanics.max_iterations", Range::Integer { min: 1, max: 100_000_000 }, "equilibrium: iteration budget per solve"),
    key("mechanics.coarse_blocks", Range::Integer { min: 0, max: 1000 }, "blocks across the disk in the CG coarse space (0: block-Jacobi only)"),
    key("mechanics.hourglass", real(0.0, 100.0, false, false), "hourglass penalty γ (total_lagrangian_cg)"),
    key("mechanics.coarse_space", Range::OneOf(variant_names::<CoarseSpace>), "how the CG coarse space treats a block a crack cuts: its parts move apart (crack_aware) or as one (rigid_blocks; docs/model.md §6)"),
    key("mechanics.step_start", Range::OneOf(variant_names::<StepStart>), "where a humidity step's equilibrium solve starts: the last step's increment extrapolated, or the last state (total_lagrangian_cg; docs/model.md §6)"),
    key("mechanics.interface_strain", Range::OneOf(variant_names::<InterfaceStrain>), "where a particle next to a stiffer or softer phase reads its stress's strain (total_lagrangian_cg)"),
    key("mechanics.round_iterations", Range::Integer { min: 0, max: 100_000_000 }, "iteration cap of the solves between failure rounds (0: full solves)"),
    key("mechanics.strain_tolerance", real(0.0, 1e-2, false, false), "re-solve when α(h0 − h) moved by more than this"),
    key("mechanics.viscosity_alpha", real(0.0, 10.0, false, false), "artificial viscosity α_Π (dynamic_relaxation)"),
    key("mechanics.viscosity_beta", real(0.0, 10.0, false, false), "artificial viscosity β_Π (dynamic_relaxation)"),
    key("mechanics.artificial_stress", real(0.0, 1.0, false, false), "artificial stress ε (dynamic_relaxation)"),
    key("mechanics.artificial_stress_exponent", Range::Integer { min: 1, max: 16 }, "artificial stress exponent n (dynamic_relaxation)"),
    // Failure and cracks (docs/model.md §7).
    key("cracks.model", Range::OneOf(variant_names::<CrackModel>), "fracture law: the crack band (default) or the seed's strength (docs/model.md §7)"),
    key("cracks.teeth", Range::Integer { min: 2, max: 1000 }, "teeth of the crack band’s saw-tooth softening (one tooth cannot hold G_f)"),
    key("cracks.softening", Range::OneOf(variant_names::<Softening>), "the crack band's softening envelope: linear, or exponential with its steep start (docs/model.md §7.1)"),
    key("cracks.max_tooth_drop", real(0.0, 1.0, true, false), "the largest share of its stress a particle of the crack band loses in one tooth's drop before its last (1: the cubic spacing's teeth only; docs/model.md §7.10)"),
    key("cracks.failure_band", real(0.0, 1.0, false, false), "per round, fail the over-stressed within this band of the most critical"),
    optional("cracks.failure_radius_mm", real(0.0, 1.0e4, true, false), "the band is taken about the most critical over-stressed particle within this distance, so fronts farther apart fail in the same round (mm; unset: the whole scene; docs/model.md §7)"),
    optional("cracks.band_cell_mm", real(0.0, 20.0, true, false), "the crack band's damage is shared by the cells of a random tessellation whose centres are at least this far apart, the band as wide as its cell (mm; unset: one particle; docs/model.md §7.12)"),
    key("cracks.band_cell_width", Range::OneOf(variant_names::<CellWidth>), "how a cell of cracks.band_cell_mm sets its band's width: its spread along the crack's normal (default), or its area over its share of the crack's length (docs/model.md §7.12)"),
    key("cracks.max_rounds", Range::Integer { min: 1, max: 1_000_000 }, "fail-and-re-solve rounds allowed per step"),
    key("cracks.adjacency_mm", real(0.0, 100.0, true, false), "damaged particles closer than this belong to one crack (mm; never less than the lattice's diagonal neighbours, 1.5 dx)"),
    key("cracks.min_opening_um", real(0.0, 1000.0, false, false), "under the crack band a damaged particle belongs to a crack from this opening (µm; 0: every damaged particle)"),
    key("cracks.min_length_mm", real(0.0, 1000.0, false, false), "a crack counts from this length of its skeleton (mm)"),
    key("cracks.dominant_length_mm", real(0.0, 1000.0, true, false), "a crack at least this long is dominant (mm)"),
    key("cracks.strength_cov", real(0.0, 0.3, false, false), "coefficient of variation of the tensile strength, a random field over the scene (docs/model.md §7.7)"),
    key("cracks.strength_correlation_mm", real(0.0, 1000.0, true, false), "correlation length of the strength's random field (mm)"),
    // Creep and ageing (docs/model.md §5.2–5.3), with the `creep` and `ageing` effects.
    key("creep.model", Range::OneOf(variant_names::<CreepModel>), "age-adjusted effective modulus or ageing Kelvin chain (docs/model.md §5.3)"),
    key("creep.fcm_mpa", real(8.0, 150.0, false, false), "mean compressive strength f_cm of Model Code 2010's basic creep φ_bc (MPa)"),
    key("creep.aging_coefficient", real(0.0, 1.0, true, false), "χ of the effective modulus E(t₀)/(1 + χ φ) (Trost–Bažant; effective_modulus)"),
    key("creep.retardation_times_days", Range::Reals { min: 0.0, max: 1e6, max_len: 12 }, "the Kelvin chain's retardation times, increasing (days; kelvin_chain)"),
    key("ageing.cement_s", real(0.0, 1.0, true, false), "the cement's s in Model Code 2010's β_cc(t) = exp(s (1 − √(28/t))): 0.20 rapid, 0.25 normal, 0.38 slow hardening"),
];

/// The key at a dotted path.
pub fn find(path: &str) -> Option<&'static KeyInfo> {
    KEYS.iter().find(|k| k.path == path)
}

/// The names an enum deserialises from, read from its serde derive: a derived enum hands its
/// list of variant names to the deserializer, which here only keeps it.
pub fn variant_names<T: DeserializeOwned>() -> &'static [&'static str] {
    #[derive(Debug)]
    struct Names(&'static [&'static str]);
    impl fmt::Display for Names {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "{:?}", self.0)
        }
    }
    impl std::error::Error for Names {}
    impl de::Error for Names {
        fn custom<M: fmt::Display>(_: M) -> Self {
            Names(&[])
        }
    }
    /// A deserializer that answers an enum request with the enum's names.
    struct Probe;
    impl<'de> de::Deserializer<'de> for Probe {
        type Error = Names;
        fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Names> {
            Err(Names(&[]))
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _name: &'static str,
            variants: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Names> {
            Err(Names(variants))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map struct identifier
            ignored_any
        }
    }
    match T::deserialize(Probe) {
        Err(Names(names)) => names,
        Ok(_) => &[],
    }
}

/// The preset name of an enum value (its serde name), e.g. `wendland_c2`.
pub fn name_of<T: Serialize>(value: &T) -> String {
    match Value::try_from(value) {
        Ok(Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(e) => format!("<{e}>"),
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Real { min, max, open_min, open_max } => {
                let lo = if open_min { "<" } else { "≤" };
                let hi = if open_max { "<" } else { "≤" };
                write!(f, "{} {lo} value {hi} {}", number(min), number(max))
            }
            Range::Integer { min, max } => {
                if max == i64::MAX {
                    write!(f, "an integer ≥ {min}")
                } else {
                    write!(f, "an integer from {min} to {max}")
                }
            }
            Range::Bool => write!(f, "true or false"),
            Range::Text => write!(f, "a string"),
            Range::OneOf(names) => write!(f, "one of {}", quoted(names())),
            Range::ListOf(names) => write!(f, "a list of distinct names from {}", quoted(names())),
            Range::Reals { min, max, max_len } => {
                write!(f, "a list of 1 to {max_len} numbers, each {} < value ≤ {}", number(min), number(max))
            }
        }
    }
}

/// A number as a reader writes it: 1e-6 rather than 0.000001.
pub fn number(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `"a", "b"`.
pub fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
}

/// A TOML value as a message shows it.
pub fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Float(x) => number(*x),
        Value::Array(items) => format!("[{}]", items.iter().map(show).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enum_names_come_from_serde() {
        assert_eq!(variant_names::<KernelKind>(), ["wendland_c2", "cubic_spline"]);
        assert_eq!(variant_names::<Effect>(), ["diffusion", "shrinkage", "cracking", "creep", "ageing"]);
        assert_eq!(name_of(&Integrator::CrankNicolson), "crank_nicolson");
    }

    #[test]
    fn ranges_render_readably() {
        assert_eq!(find("aggregates.pa").unwrap().range.to_string(), "0 ≤ value < 1");
        assert_eq!(find("drying.dh_m2_per_s").unwrap().range.to_string(), "0 < value ≤ 1e-6");
    }
}
