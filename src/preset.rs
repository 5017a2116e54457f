//! Preset files: TOML scenes with fixed key paths (SPEC §9, §13), inheritance from a base
//! preset, `--set KEY=VALUE` overrides, and validation that names the key, the value and the
//! allowed range. A preset resolves to a [`SimulationConfig`] for the solver.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use toml::{Table, Value};

use crate::solver::diffusion::{BoundaryTreatment, DiffusionOperator, DiffusionOptions, Integrator};
use crate::solver::failure::FailureOptions;
use crate::solver::kernel::KernelKind;
use crate::solver::materials::{Materials, PhaseMaterial};
use crate::solver::mechanics::{MechanicsOptions, MechanicsSolverKind};
use crate::solver::meso::MesoConfig;
use crate::solver::{Effects, SimulationConfig, TimeStepping};

/// Effects this build can compute.
pub const AVAILABLE_EFFECTS: &[&str] = &["diffusion", "shrinkage", "cracking"];
/// Effects SPEC §8 names.
pub const ALL_EFFECTS: &[&str] = &["diffusion", "shrinkage", "cracking"];

/// A preset problem, always naming the key (dotted path) it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PresetError {
    #[error("cannot read preset {path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("preset {path} is not valid TOML: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("no preset named `{name}` (looked for {looked}); `workbench presets` lists the presets")]
    NotFound { name: String, looked: String },
    #[error("unknown key `{key}`{hint}")]
    UnknownKey { key: String, hint: String },
    #[error("key `{key}` = {value}: expected {expected}")]
    WrongType { key: String, value: String, expected: String },
    #[error("key `{key}` = {value} is out of range (allowed: {allowed})")]
    OutOfRange { key: String, value: String, allowed: String },
    #[error("key `{key}`: {message}")]
    Invalid { key: String, message: String },
    #[error("--set {arg}: expected KEY=VALUE with a TOML value, e.g. --set aggregates.pa=0.2")]
    BadSet { arg: String },
}

/// The type and allowed range of a key.
#[derive(Clone, Copy, Debug)]
enum Ty {
    /// A real number in a range; `open_*` excludes the end point.
    Float {
        min: f64,
        max: f64,
        open_min: bool,
        open_max: bool,
    },
    Int {
        min: i64,
        max: i64,
    },
    Bool,
    /// A string; an empty list accepts any string.
    Str(&'static [&'static str]),
    /// A list of distinct strings from the given set.
    StrList(&'static [&'static str]),
}

#[derive(Clone, Copy, Debug)]
enum Default {
    F(f64),
    I(i64),
    B(bool),
    S(&'static str),
    L(&'static [&'static str]),
    /// No default: the key is optional and absent means "not set".
    Unset,
}

struct KeySpec {
    path: &'static str,
    ty: Ty,
    default: Default,
    help: &'static str,
}

const fn float(min: f64, max: f64, open_min: bool, open_max: bool) -> Ty {
    Ty::Float { min, max, open_min, open_max }
}

const KERNELS: &[&str] = &["wendland_c2", "cubic_spline"];
const OPERATORS: &[&str] = &["single_pass", "two_step"];
const BOUNDARIES: &[&str] = &["ghost_wall", "ghost_ring", "fixed_surface"];
const INTEGRATORS: &[&str] = &["crank_nicolson", "implicit_euler", "explicit_euler"];
const MECHANICS_SOLVERS: &[&str] = &["total_lagrangian_cg", "dynamic_relaxation"];

/// Every key a preset may hold. The first block is the fixed contract of SPEC §13.
#[rustfmt::skip]
const KEYS: &[KeySpec] = &[
    KeySpec { path: "description", ty: Ty::Str(&[]), default: Default::S(""), help: "what this preset varies" },
    KeySpec { path: "inherits", ty: Ty::Str(&[]), default: Default::Unset, help: "preset this one extends (a name beside it, or a path)" },
    KeySpec { path: "effects", ty: Ty::StrList(ALL_EFFECTS), default: Default::L(&["diffusion"]), help: "physics to compute (SPEC §8)" },
    KeySpec { path: "seed", ty: Ty::Int { min: 0, max: i64::MAX }, default: Default::I(1), help: "meso-structure seed" },
    KeySpec { path: "geometry.diameter_mm", ty: float(1.0, 10_000.0, false, false), default: Default::F(100.0), help: "disk diameter (mm)" },
    KeySpec { path: "geometry.dx_mm", ty: float(0.01, 50.0, false, false), default: Default::F(0.5), help: "particle spacing (mm)" },
    KeySpec { path: "geometry.h_over_dx", ty: float(1.0, 3.0, false, false), default: Default::F(1.3), help: "smoothing length over spacing" },
    KeySpec { path: "aggregates.pa", ty: float(0.0, 1.0, false, true), default: Default::F(0.3), help: "aggregate area fraction" },
    KeySpec { path: "aggregates.d_min_mm", ty: float(0.0, 1000.0, true, false), default: Default::F(2.0), help: "smallest aggregate diameter (mm)" },
    KeySpec { path: "aggregates.d_max_mm", ty: float(0.0, 1000.0, true, false), default: Default::F(20.0), help: "largest aggregate diameter (mm)" },
    KeySpec { path: "aggregates.max_attempts", ty: Ty::Int { min: 1, max: 1_000_000_000 }, default: Default::I(2_000_000), help: "placement attempts before giving up" },
    KeySpec { path: "drying.h0", ty: float(0.0, 1.0, true, false), default: Default::F(1.0), help: "initial relative humidity" },
    KeySpec { path: "drying.h_boundary", ty: float(0.0, 1.0, false, false), default: Default::F(0.45), help: "boundary relative humidity" },
    KeySpec { path: "drying.t_end_days", ty: float(0.0, 36_500.0, true, false), default: Default::F(28.0), help: "drying time (days)" },
    KeySpec { path: "drying.dh_m2_per_s", ty: float(0.0, 1e-6, true, false), default: Default::F(4e-10), help: "mortar humidity diffusivity (m²/s)" },
    KeySpec { path: "drying.alpha", ty: float(0.0, 0.01, false, false), default: Default::F(2e-4), help: "shrinkage coefficient per unit humidity" },
    KeySpec { path: "record.every", ty: Ty::Int { min: 1, max: 1_000_000_000 }, default: Default::I(1), help: "record every N steps" },
    // Materials (SPEC §3).
    KeySpec { path: "materials.mortar.e_gpa", ty: float(0.0, 1000.0, true, false), default: Default::F(28.0), help: "Young's modulus (GPa)" },
    KeySpec { path: "materials.mortar.nu", ty: float(0.0, 0.5, false, true), default: Default::F(0.2), help: "Poisson's ratio" },
    KeySpec { path: "materials.mortar.strength_mpa", ty: float(0.0, 1000.0, true, false), default: Default::F(2.0), help: "tensile strength (MPa)" },
    KeySpec { path: "materials.mortar.density_kg_m3", ty: float(0.0, 100_000.0, true, false), default: Default::F(2200.0), help: "density (kg/m³)" },
    KeySpec { path: "materials.itz.e_gpa", ty: float(0.0, 1000.0, true, false), default: Default::F(24.0), help: "Young's modulus (GPa)" },
    KeySpec { path: "materials.itz.nu", ty: float(0.0, 0.5, false, true), default: Default::F(0.2), help: "Poisson's ratio" },
    KeySpec { path: "materials.itz.strength_mpa", ty: float(0.0, 1000.0, true, false), default: Default::F(1.0), help: "tensile strength (MPa)" },
    KeySpec { path: "materials.itz.density_kg_m3", ty: float(0.0, 100_000.0, true, false), default: Default::F(2100.0), help: "density (kg/m³)" },
    KeySpec { path: "materials.itz.diffusivity_ratio", ty: float(0.0, 1e6, true, false), default: Default::F(2.0), help: "ITZ diffusivity / Dh" },
    KeySpec { path: "materials.aggregate.e_gpa", ty: float(0.0, 1000.0, true, false), default: Default::F(72.0), help: "Young's modulus (GPa)" },
    KeySpec { path: "materials.aggregate.nu", ty: float(0.0, 0.5, false, true), default: Default::F(0.2), help: "Poisson's ratio" },
    KeySpec { path: "materials.aggregate.density_kg_m3", ty: float(0.0, 100_000.0, true, false), default: Default::F(2650.0), help: "density (kg/m³)" },
    KeySpec { path: "materials.aggregate.diffusivity_ratio", ty: float(0.0, 1e6, true, false), default: Default::F(0.01), help: "aggregate diffusivity / Dh" },
    // Numerics (SPEC §4, §11).
    KeySpec { path: "numerics.kernel", ty: Ty::Str(KERNELS), default: Default::S("wendland_c2"), help: "SPH kernel" },
    KeySpec { path: "numerics.kernel_correction", ty: Ty::Bool, default: Default::B(true), help: "renormalise operators on the lattice stencil" },
    KeySpec { path: "numerics.diffusion_operator", ty: Ty::Str(OPERATORS), default: Default::S("single_pass"), help: "humidity operator" },
    KeySpec { path: "numerics.boundary", ty: Ty::Str(BOUNDARIES), default: Default::S("ghost_wall"), help: "boundary humidity treatment" },
    KeySpec { path: "numerics.integrator", ty: Ty::Str(INTEGRATORS), default: Default::S("crank_nicolson"), help: "time integrator" },
    KeySpec { path: "numerics.dt_s", ty: float(0.0, 1e9, true, false), default: Default::Unset, help: "fixed time step (s); unset: ramp (implicit) or 0.9 of the bound (explicit)" },
    KeySpec { path: "numerics.dt_initial_s", ty: float(0.0, 1e9, true, false), default: Default::F(60.0), help: "first step of the ramp (s)" },
    KeySpec { path: "numerics.dt_growth", ty: float(1.0, 10.0, false, false), default: Default::F(1.1), help: "ramp growth factor per step" },
    KeySpec { path: "numerics.dt_max_s", ty: float(0.0, 1e9, true, false), default: Default::F(86_400.0), help: "largest ramp step (s)" },
    KeySpec { path: "numerics.cg_tolerance", ty: float(0.0, 1e-2, true, false), default: Default::F(1e-8), help: "implicit solve: ‖residual‖₂ bound" },
    KeySpec { path: "numerics.cg_max_iterations", ty: Ty::Int { min: 1, max: 10_000_000 }, default: Default::I(20_000), help: "implicit solve: iteration cap" },
    // Mechanics (SPEC §5–6).
    KeySpec { path: "mechanics.solver", ty: Ty::Str(MECHANICS_SOLVERS), default: Default::S("total_lagrangian_cg"), help: "quasi-static solver" },
    KeySpec { path: "mechanics.tolerance", ty: float(0.0, 0.1, true, false), default: Default::F(1e-4), help: "equilibrium: relative residual force" },
    KeySpec { path: "mechanics.max_iterations", ty: Ty::Int { min: 1, max: 100_000_000 }, default: Default::I(50_000), help: "equilibrium: iteration budget per solve" },
    KeySpec { path: "mechanics.coarse_blocks", ty: Ty::Int { min: 0, max: 1000 }, default: Default::I(32), help: "blocks across the disk in the CG coarse space (0: block-Jacobi only)" },
    KeySpec { path: "mechanics.hourglass", ty: float(0.0, 100.0, false, false), default: Default::F(1.0), help: "hourglass penalty γ (total_lagrangian_cg)" },
    KeySpec { path: "mechanics.round_iterations", ty: Ty::Int { min: 0, max: 100_000_000 }, default: Default::I(0), help: "iteration cap of the solves between failure rounds (0: full solves)" },
    KeySpec { path: "mechanics.strain_tolerance", ty: float(0.0, 1e-2, false, false), default: Default::F(5e-7), help: "re-solve when α(h0 − h) moved by more than this" },
    KeySpec { path: "mechanics.viscosity_alpha", ty: float(0.0, 10.0, false, false), default: Default::F(1.0), help: "artificial viscosity α_Π (dynamic_relaxation)" },
    KeySpec { path: "mechanics.viscosity_beta", ty: float(0.0, 10.0, false, false), default: Default::F(0.0), help: "artificial viscosity β_Π (dynamic_relaxation)" },
    KeySpec { path: "mechanics.artificial_stress", ty: float(0.0, 1.0, false, false), default: Default::F(0.3), help: "artificial stress ε (dynamic_relaxation)" },
    KeySpec { path: "mechanics.artificial_stress_exponent", ty: Ty::Int { min: 1, max: 16 }, default: Default::I(4), help: "artificial stress exponent n (dynamic_relaxation)" },
    // Failure and cracks (SPEC §7).
    KeySpec { path: "cracks.failure_band", ty: float(0.0, 1.0, false, false), default: Default::F(0.05), help: "per round, fail the over-stressed within this band of the most critical" },
    KeySpec { path: "cracks.max_rounds", ty: Ty::Int { min: 1, max: 1_000_000 }, default: Default::I(2_000), help: "fail-and-re-solve rounds allowed per step" },
    KeySpec { path: "cracks.dominant_length_mm", ty: float(0.0, 1000.0, true, false), default: Default::F(10.0), help: "a crack at least this long is dominant (mm)" },
];

fn spec(path: &str) -> Option<&'static KeySpec> {
    KEYS.iter().find(|k| k.path == path)
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Ty::Float { min, max, open_min, open_max } => {
                let lo = if open_min { "<" } else { "≤" };
                let hi = if open_max { "<" } else { "≤" };
                write!(f, "{} {lo} value {hi} {}", num(min), num(max))
            }
            Ty::Int { min, max } => {
                if max == i64::MAX {
                    write!(f, "an integer ≥ {min}")
                } else {
                    write!(f, "an integer from {min} to {max}")
                }
            }
            Ty::Bool => write!(f, "true or false"),
            Ty::Str([]) => write!(f, "a string"),
            Ty::Str(allowed) => write!(f, "one of {}", quoted(allowed)),
            Ty::StrList(allowed) => write!(f, "a list of distinct names from {}", quoted(allowed)),
        }
    }
}

/// A number as a reader writes it: 1e-6 rather than 0.000001.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Float(x) => num(*x),
        other => other.to_string(),
    }
}

/// Checks one leaf value against its key's spec.
fn check_value(key: &str, spec: &KeySpec, v: &Value) -> Result<(), PresetError> {
    let wrong = |expected: String| PresetError::WrongType { key: key.to_string(), value: show(v), expected };
    let out_of_range =
        || PresetError::OutOfRange { key: key.to_string(), value: show(v), allowed: spec.ty.to_string() };
    match spec.ty {
        Ty::Float { min, max, open_min, open_max } => {
            let x = match v {
                Value::Float(x) => *x,
                Value::Integer(i) => *i as f64,
                _ => return Err(wrong(format!("a number ({})", spec.ty))),
            };
            let above_min = if open_min { x > min } else { x >= min };
            let below_max = if open_max { x < max } else { x <= max };
            if !x.is_finite() || !above_min || !below_max {
                return Err(out_of_range());
            }
        }
        Ty::Int { min, max } => {
            let Value::Integer(i) = v else { return Err(wrong(format!("an integer ({})", spec.ty))) };
            if *i < min || *i > max {
                return Err(out_of_range());
            }
        }
        Ty::Bool => {
            if !v.is_bool() {
                return Err(wrong("true or false".into()));
            }
        }
        Ty::Str(allowed) => {
            let Value::String(s) = v else { return Err(wrong(spec.ty.to_string())) };
            if !allowed.is_empty() && !allowed.contains(&s.as_str()) {
                return Err(out_of_range());
            }
        }
        Ty::StrList(allowed) => {
            let Value::Array(items) = v else { return Err(wrong(spec.ty.to_string())) };
            let mut seen = Vec::new();
            for item in items {
                let Value::String(s) = item else { return Err(wrong(spec.ty.to_string())) };
                if !allowed.contains(&s.as_str()) || seen.contains(s) {
                    return Err(out_of_range());
                }
                seen.push(s.clone());
            }
        }
    }
    Ok(())
}

/// Flattens a table into dotted leaf paths (arrays are leaves).
fn flatten(prefix: &str, table: &Table, out: &mut Vec<(String, Value)>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(t) => flatten(&path, t, out),
            other => out.push((path, other.clone())),
        }
    }
}

/// Suggests the known keys under the same section, for an unknown-key message.
fn hint_for(key: &str) -> String {
    let section = key.rsplit_once('.').map(|(s, _)| s).unwrap_or("");
    let siblings: Vec<&str> = KEYS
        .iter()
        .filter(|k| k.path.rsplit_once('.').map(|(s, _)| s).unwrap_or("") == section)
        .map(|k| k.path)
        .collect();
    if siblings.is_empty() {
        let sections: Vec<&str> = {
            let mut s: Vec<&str> = KEYS.iter().filter_map(|k| k.path.split_once('.').map(|(a, _)| a)).collect();
            s.dedup();
            s
        };
        format!(" (known sections: {})", sections.join(", "))
    } else {
        format!(" (known keys here: {})", siblings.join(", "))
    }
}

/// Deep merge: `over` wins.
fn merge(base: &mut Table, over: &Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Sets a dotted key in a table, creating sections.
fn set_path(table: &mut Table, path: &str, value: Value) -> Result<(), PresetError> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let leaf = parts.pop().unwrap_or_default();
    let mut t = table;
    let mut walked = String::new();
    for p in parts {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(p);
        let entry = t.entry(p.to_string()).or_insert_with(|| Value::Table(Table::new()));
        match entry {
            Value::Table(inner) => t = inner,
            _ => {
                return Err(PresetError::Invalid { key: walked, message: "is a value, not a section".into() });
            }
        }
    }
    t.insert(leaf.to_string(), value);
    Ok(())
}

/// Parses `KEY=VALUE`; VALUE is TOML (`0.2`, `"x"`, `["diffusion"]`), and a bare word that is
/// not TOML is taken as a string (`--set numerics.kernel=cubic_spline`).
pub fn parse_set(arg: &str) -> Result<(String, Value), PresetError> {
    let (key, raw) = arg.split_once('=').ok_or_else(|| PresetError::BadSet { arg: arg.to_string() })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(PresetError::BadSet { arg: arg.to_string() });
    }
    let raw = raw.trim();
    let value = match format!("v = {raw}").parse::<Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| PresetError::BadSet { arg: arg.to_string() })?,
        Err(_) if !raw.is_empty() && !raw.contains(['"', '[', ']', '{', '}', '\'']) => Value::String(raw.to_string()),
        Err(_) => return Err(PresetError::BadSet { arg: arg.to_string() }),
    };
    Ok((key.to_string(), value))
}

/// A loaded, validated preset.
#[derive(Clone, Debug)]
pub struct Preset {
    /// The preset's name (file stem).
    pub name: String,
    pub description: String,
    /// The preset file and the files it inherits from, child first.
    pub files: Vec<PathBuf>,
    /// Every key of the schema with its resolved value (defaults filled in), by dotted path.
    pub values: BTreeMap<String, Value>,
    /// The `--set` overrides applied, as given.
    pub overrides: Vec<(String, Value)>,
}

/// Finds a preset by name (`D1` → `<dir>/D1.toml`) or path.
pub fn locate(name_or_path: &str, presets_dir: &Path) -> Result<PathBuf, PresetError> {
    let as_path = Path::new(name_or_path);
    if name_or_path.ends_with(".toml") || name_or_path.contains(std::path::MAIN_SEPARATOR) || name_or_path.contains('/')
    {
        if as_path.is_file() {
            return Ok(as_path.to_path_buf());
        }
        return Err(PresetError::NotFound { name: name_or_path.to_string(), looked: as_path.display().to_string() });
    }
    let candidate = presets_dir.join(format!("{name_or_path}.toml"));
    if candidate.is_file() {
        return Ok(candidate);
    }
    Err(PresetError::NotFound { name: name_or_path.to_string(), looked: candidate.display().to_string() })
}

fn read_table(path: &Path) -> Result<Table, PresetError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| PresetError::Io { path: path.to_path_buf(), message: e.to_string() })?;
    text.parse::<Table>().map_err(|e| PresetError::Parse { path: path.to_path_buf(), message: e.to_string() })
}

impl Preset {
    /// Loads a preset file, its ancestors and the overrides, and validates the result.
    pub fn load(path: &Path, overrides: &[(String, Value)]) -> Result<Preset, PresetError> {
        // Walk the inheritance chain, child first.
        let mut chain: Vec<(PathBuf, Table)> = Vec::new();
        let mut next = Some(path.to_path_buf());
        while let Some(p) = next.take() {
            let canonical = p.canonicalize().unwrap_or_else(|_| p.clone());
            if chain.iter().any(|(q, _)| q.canonicalize().unwrap_or_else(|_| q.clone()) == canonical) {
                return Err(PresetError::Invalid {
                    key: "inherits".into(),
                    message: format!("{} inherits from itself", p.display()),
                });
            }
            let table = read_table(&p)?;
            if let Some(parent) = table.get("inherits") {
                let Value::String(parent) = parent else {
                    return Err(PresetError::WrongType {
                        key: "inherits".into(),
                        value: show(parent),
                        expected: "a string".into(),
                    });
                };
                let dir = p.parent().unwrap_or(Path::new("."));
                let parent_path =
                    if parent.ends_with(".toml") { dir.join(parent) } else { dir.join(format!("{parent}.toml")) };
                if !parent_path.is_file() {
                    return Err(PresetError::Invalid {
                        key: "inherits".into(),
                        message: format!("\"{parent}\": no such preset ({})", parent_path.display()),
                    });
                }
                next = Some(parent_path);
            }
            chain.push((p, table));
        }
        let mut merged = Table::new();
        for (_, t) in chain.iter().rev() {
            merge(&mut merged, t);
        }
        // A child's description is its own: never inherit the parent's.
        match chain[0].1.get("description") {
            Some(d) => {
                merged.insert("description".into(), d.clone());
            }
            None => {
                merged.remove("description");
            }
        }
        for (k, v) in overrides {
            set_path(&mut merged, k, v.clone())?;
        }
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::from_table(name, chain.into_iter().map(|(p, _)| p).collect(), &merged, overrides)
    }

    fn from_table(
        name: String,
        files: Vec<PathBuf>,
        merged: &Table,
        overrides: &[(String, Value)],
    ) -> Result<Preset, PresetError> {
        let mut leaves = Vec::new();
        flatten("", merged, &mut leaves);
        let mut values = BTreeMap::new();
        for (key, v) in leaves {
            let Some(s) = spec(&key) else {
                return Err(PresetError::UnknownKey { hint: hint_for(&key), key });
            };
            check_value(&key, s, &v)?;
            values.insert(key, v);
        }
        for k in KEYS {
            if values.contains_key(k.path) {
                continue;
            }
            let v = match k.default {
                Default::F(x) => Value::Float(x),
                Default::I(i) => Value::Integer(i),
                Default::B(b) => Value::Boolean(b),
                Default::S(s) => Value::String(s.to_string()),
                Default::L(l) => Value::Array(l.iter().map(|s| Value::String(s.to_string())).collect()),
                Default::Unset => continue,
            };
            values.insert(k.path.to_string(), v);
        }
        let description = match values.get("description") {
            Some(Value::String(s)) => s.clone(),
            _ => String::new(),
        };
        let preset = Preset { name, description, files, values, overrides: overrides.to_vec() };
        preset.check_consistency()?;
        Ok(preset)
    }

    /// A number (floats and integers both read as f64).
    pub fn f64(&self, key: &str) -> f64 {
        match self.values.get(key) {
            Some(Value::Float(x)) => *x,
            Some(Value::Integer(i)) => *i as f64,
            _ => panic!("preset key {key} is not a number"),
        }
    }
    pub fn opt_f64(&self, key: &str) -> Option<f64> {
        self.values.contains_key(key).then(|| self.f64(key))
    }
    pub fn i64(&self, key: &str) -> i64 {
        match self.values.get(key) {
            Some(Value::Integer(i)) => *i,
            _ => panic!("preset key {key} is not an integer"),
        }
    }
    pub fn str(&self, key: &str) -> &str {
        match self.values.get(key) {
            Some(Value::String(s)) => s,
            _ => panic!("preset key {key} is not a string"),
        }
    }
    pub fn bool(&self, key: &str) -> bool {
        match self.values.get(key) {
            Some(Value::Boolean(b)) => *b,
            _ => panic!("preset key {key} is not a boolean"),
        }
    }
    pub fn effect_names(&self) -> Vec<String> {
        match self.values.get("effects") {
            Some(Value::Array(a)) => a.iter().filter_map(|v| v.as_str().map(str::to_string)).collect(),
            _ => Vec::new(),
        }
    }

    /// Relations between keys that a single range cannot express.
    fn check_consistency(&self) -> Result<(), PresetError> {
        let invalid = |key: &str, message: String| Err(PresetError::Invalid { key: key.into(), message });
        let effects = self.effect_names();
        if effects.is_empty() {
            return invalid("effects", format!("must name at least one effect (allowed: {})", quoted(ALL_EFFECTS)));
        }
        for e in &effects {
            if !AVAILABLE_EFFECTS.contains(&e.as_str()) {
                return invalid(
                    "effects",
                    format!("\"{e}\" is not available in this version (available: {})", quoted(AVAILABLE_EFFECTS)),
                );
            }
        }
        let has = |e: &str| effects.iter().any(|x| x == e);
        if has("shrinkage") && !has("diffusion") {
            return invalid("effects", "\"shrinkage\" needs \"diffusion\" (the humidity drives it)".into());
        }
        if has("cracking") && !has("shrinkage") {
            return invalid("effects", "\"cracking\" needs \"shrinkage\" (the stress drives it)".into());
        }
        let (d_min, d_max) = (self.f64("aggregates.d_min_mm"), self.f64("aggregates.d_max_mm"));
        let diameter = self.f64("geometry.diameter_mm");
        if d_min > d_max {
            return invalid(
                "aggregates.d_min_mm",
                format!("= {d_min} exceeds aggregates.d_max_mm = {d_max} (allowed: d_min_mm ≤ d_max_mm)"),
            );
        }
        if self.f64("aggregates.pa") > 0.0 && d_max >= diameter {
            return invalid(
                "aggregates.d_max_mm",
                format!("= {d_max} does not fit in the disk (allowed: below geometry.diameter_mm = {diameter})"),
            );
        }
        let dx = self.f64("geometry.dx_mm");
        if dx > diameter / 8.0 {
            return invalid(
                "geometry.dx_mm",
                format!("= {dx} leaves too few particles (allowed: ≤ geometry.diameter_mm / 8 = {})", diameter / 8.0),
            );
        }
        let (h0, hb) = (self.f64("drying.h0"), self.f64("drying.h_boundary"));
        if hb > h0 {
            return invalid(
                "drying.h_boundary",
                format!("= {hb} is above drying.h0 = {h0} (allowed: 0 ≤ h_boundary ≤ h0)"),
            );
        }
        let (dt0, dt_max) = (self.f64("numerics.dt_initial_s"), self.f64("numerics.dt_max_s"));
        if dt0 > dt_max {
            return invalid("numerics.dt_initial_s", format!("= {dt0} exceeds numerics.dt_max_s = {dt_max}"));
        }
        let op = self.str("numerics.diffusion_operator");
        let boundary = self.str("numerics.boundary");
        let integrator = self.str("numerics.integrator");
        if op == "two_step" && boundary == "ghost_wall" {
            return invalid("numerics.boundary", "\"ghost_wall\" is defined for the single_pass operator only (allowed with two_step: \"ghost_ring\", \"fixed_surface\")".into());
        }
        if op == "two_step" && boundary == "fixed_surface" && integrator != "explicit_euler" {
            return invalid("numerics.boundary", "\"fixed_surface\" with two_step needs numerics.integrator = \"explicit_euler\" (its truncated stencils are not symmetric, so CG cannot solve them)".into());
        }
        Ok(())
    }

    /// The record cadence.
    pub fn record_every(&self) -> u64 {
        self.i64("record.every") as u64
    }

    /// The solver configuration in SI units.
    pub fn to_config(&self) -> SimulationConfig {
        let effects = self.effect_names();
        let has = |e: &str| effects.iter().any(|x| x == e);
        let phase = |name: &str, strength: bool, shrinkage_ratio: f64, diffusivity_ratio: f64| PhaseMaterial {
            youngs_modulus_pa: self.f64(&format!("materials.{name}.e_gpa")) * 1e9,
            poisson_ratio: self.f64(&format!("materials.{name}.nu")),
            tensile_strength_pa: strength.then(|| self.f64(&format!("materials.{name}.strength_mpa")) * 1e6),
            shrinkage_ratio,
            diffusivity_ratio,
            density_kg_m3: self.f64(&format!("materials.{name}.density_kg_m3")),
        };
        let materials = Materials {
            mortar: phase("mortar", true, 1.0, 1.0),
            itz: phase("itz", true, 1.0, self.f64("materials.itz.diffusivity_ratio")),
            aggregate: phase("aggregate", false, 0.0, self.f64("materials.aggregate.diffusivity_ratio")),
        };
        SimulationConfig {
            effects: Effects { diffusion: has("diffusion"), shrinkage: has("shrinkage"), cracking: has("cracking") },
            radius_m: 0.5e-3 * self.f64("geometry.diameter_mm"),
            dx_m: 1e-3 * self.f64("geometry.dx_mm"),
            h_over_dx: self.f64("geometry.h_over_dx"),
            kernel: KernelKind::from_name(self.str("numerics.kernel")).expect("validated"),
            meso: MesoConfig {
                pa: self.f64("aggregates.pa"),
                d_min: 1e-3 * self.f64("aggregates.d_min_mm"),
                d_max: 1e-3 * self.f64("aggregates.d_max_mm"),
                seed: self.i64("seed") as u64,
                max_attempts: self.i64("aggregates.max_attempts") as u64,
            },
            materials,
            h0: self.f64("drying.h0"),
            h_boundary: self.f64("drying.h_boundary"),
            t_end_s: self.f64("drying.t_end_days") * 86_400.0,
            dh_m2_per_s: self.f64("drying.dh_m2_per_s"),
            alpha: self.f64("drying.alpha"),
            diffusion: DiffusionOptions {
                operator: DiffusionOperator::from_name(self.str("numerics.diffusion_operator")).expect("validated"),
                boundary: BoundaryTreatment::from_name(self.str("numerics.boundary")).expect("validated"),
                integrator: Integrator::from_name(self.str("numerics.integrator")).expect("validated"),
                cg_tolerance: self.f64("numerics.cg_tolerance"),
                cg_max_iterations: self.i64("numerics.cg_max_iterations") as usize,
                kernel_correction: self.bool("numerics.kernel_correction"),
            },
            time: TimeStepping {
                fixed_dt_s: self.opt_f64("numerics.dt_s"),
                dt_initial_s: self.f64("numerics.dt_initial_s"),
                dt_growth: self.f64("numerics.dt_growth"),
                dt_max_s: self.f64("numerics.dt_max_s"),
            },
            mechanics: MechanicsOptions {
                solver: MechanicsSolverKind::from_name(self.str("mechanics.solver")).expect("validated"),
                tolerance: self.f64("mechanics.tolerance"),
                max_iterations: self.i64("mechanics.max_iterations") as usize,
                hourglass: self.f64("mechanics.hourglass"),
                coarse_blocks: self.i64("mechanics.coarse_blocks") as usize,
                strain_tolerance: self.f64("mechanics.strain_tolerance"),
                round_iterations: self.i64("mechanics.round_iterations") as usize,
                viscosity_alpha: self.f64("mechanics.viscosity_alpha"),
                viscosity_beta: self.f64("mechanics.viscosity_beta"),
                artificial_stress: self.f64("mechanics.artificial_stress"),
                artificial_stress_exponent: self.i64("mechanics.artificial_stress_exponent") as i32,
            },
            failure: FailureOptions {
                band: self.f64("cracks.failure_band"),
                max_rounds: self.i64("cracks.max_rounds") as usize,
            },
            dominant_crack_length_m: 1e-3 * self.f64("cracks.dominant_length_mm"),
        }
    }

    /// The resolved parameters as TOML text, sections in order (for the recording's log).
    pub fn to_toml(&self) -> String {
        let mut root = Table::new();
        for (k, v) in &self.values {
            set_path(&mut root, k, v.clone()).expect("schema paths are consistent");
        }
        toml::to_string(&root).unwrap_or_default()
    }
}

/// Every key with its allowed values, default and meaning, for `workbench keys`.
pub fn key_table() -> Vec<(String, String, String, String)> {
    KEYS.iter()
        .map(|k| {
            let default = match k.default {
                Default::F(x) => num(x),
                Default::I(i) => i.to_string(),
                Default::B(b) => b.to_string(),
                Default::S(s) => format!("\"{s}\""),
                Default::L(l) => format!("[{}]", quoted(l)),
                Default::Unset => "(unset)".into(),
            };
            (k.path.to_string(), k.ty.to_string(), default, k.help.to_string())
        })
        .collect()
}

/// Name and description of every preset in a directory, sorted by name.
pub fn list(dir: &Path) -> Result<Vec<(String, String)>, PresetError> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| PresetError::Io { path: dir.to_path_buf(), message: e.to_string() })?;
    let mut out = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let description = match read_table(&path) {
            Ok(t) => t.get("description").and_then(|d| d.as_str()).unwrap_or("(no description)").to_string(),
            Err(e) => format!("(unreadable: {e})"),
        };
        out.push((name, description));
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_values_parse_as_toml_or_bare_strings() {
        assert_eq!(parse_set("aggregates.pa=0").unwrap(), ("aggregates.pa".into(), Value::Integer(0)));
        assert_eq!(parse_set("drying.alpha = 3e-4").unwrap(), ("drying.alpha".into(), Value::Float(3e-4)));
        assert_eq!(parse_set("numerics.kernel=cubic_spline").unwrap().1, Value::String("cubic_spline".into()));
        assert_eq!(
            parse_set("effects=[\"diffusion\"]").unwrap().1,
            Value::Array(vec![Value::String("diffusion".into())])
        );
        assert!(matches!(parse_set("nokey"), Err(PresetError::BadSet { .. })));
        assert!(matches!(parse_set("effects=[\"diffusion\""), Err(PresetError::BadSet { .. })));
    }

    #[test]
    fn ranges_render_readably() {
        assert_eq!(spec("aggregates.pa").unwrap().ty.to_string(), "0 ≤ value < 1");
        assert_eq!(spec("drying.dh_m2_per_s").unwrap().ty.to_string(), "0 < value ≤ 1e-6");
    }
}
