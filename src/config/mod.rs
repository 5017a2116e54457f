//! Presets: TOML scenes (docs/model.md §13) with inheritance from a base preset and
//! `--set KEY=VALUE` overrides, merged as TOML tables first, then validated in one pass and
//! deserialised into the typed [`Scene`]. A preset resolves to the solver's
//! [`SimulationConfig`]; the solver's set-up errors are mapped back to the keys here.
//!
//! A new preset key is a field of its section in [`schema`] (with its default) and one line in
//! [`keys::KEYS`] (range and meaning); [`Preset::to_config`] hands it to the solver.

pub mod keys;
pub mod schema;
mod validate;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use toml::{Table, Value};

use crate::solver::ageing::Ageing;
use crate::solver::band_cells::{Band, CellBand};
use crate::solver::creep::BasicCreep;
use crate::solver::diffusion::{DiffusionError, DiffusionOptions, DiffusivityModel, SurfaceExchange};
use crate::solver::environment::{Environment, HumidityRecord, Tide};
use crate::solver::failure::{FailureOptions, FailureScope};
use crate::solver::flaws::StrengthScatter;
use crate::solver::materials::{Materials, PhaseMaterial};
use crate::solver::mechanics::MechanicsOptions;
use crate::solver::meso::{MesoConfig, MesoError};
use crate::solver::units::{M_PER_MM, M_PER_UM, PA_PER_GPA, PA_PER_MPA, SECONDS_PER_DAY};
use crate::solver::{
    CreepConfig, Effects, FractureConfig, SetupError, Shape, SimulationConfig, StripConfig, TimeStepping,
};
pub use schema::Scene;
use schema::{DiffusivityKind, EnvironmentKind, ShapeKind};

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

/// A loaded, validated preset.
#[derive(Clone, Debug)]
pub struct Preset {
    /// The preset's name (file stem).
    pub name: String,
    /// The preset file and the files it inherits from, child first.
    pub files: Vec<PathBuf>,
    /// Every key, typed, with the defaults filled in.
    pub scene: Scene,
    /// The `--set` overrides applied, as given.
    pub overrides: Vec<(String, Value)>,
    /// The measured record of `environment.kind = "table"`, read from its file.
    pub environment_record: Option<HumidityRecord>,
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
                        value: keys::show(parent),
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
        validate::check_leaves(&merged)?;
        let scene: Scene = Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| PresetError::Invalid { key: "(preset)".into(), message: e.to_string() })?;
        validate::check_consistency(&scene)?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let environment_record = match (&scene.environment.kind, &scene.environment.file) {
            (EnvironmentKind::Table, Some(file)) => {
                let dir = path.parent().unwrap_or(Path::new("."));
                Some(read_humidity_record(&dir.join(file), file)?)
            }
            _ => None,
        };
        Ok(Preset {
            name,
            files: chain.into_iter().map(|(p, _)| p).collect(),
            scene,
            overrides: overrides.to_vec(),
            environment_record,
        })
    }

    /// What this preset varies.
    pub fn description(&self) -> &str {
        &self.scene.description
    }

    /// Every key with its resolved value, by dotted path (the summary's `parameters`).
    pub fn values(&self) -> BTreeMap<String, Value> {
        self.scene.values()
    }

    /// The resolved parameters as TOML text, sections in order (for the recording's log).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.scene).unwrap_or_default()
    }

    /// The record cadence.
    pub fn record_every(&self) -> u64 {
        self.scene.record.every
    }

    /// The solver configuration in SI units.
    pub fn to_config(&self) -> SimulationConfig {
        let s = &self.scene;
        let m = &s.materials;
        let phase =
            |e_gpa: f64, nu: f64, strength_mpa: Option<f64>, shrinkage_ratio, diffusivity_ratio, density, gf| {
                PhaseMaterial {
                    youngs_modulus_pa: e_gpa * PA_PER_GPA,
                    poisson_ratio: nu,
                    tensile_strength_pa: strength_mpa.map(|v| v * PA_PER_MPA),
                    shrinkage_ratio,
                    diffusivity_ratio,
                    density_kg_m3: density,
                    fracture_energy_n_per_m: gf,
                }
            };
        // Mortar is the reference phase (diffusivity Dh); aggregates neither shrink nor fail.
        let materials = Materials {
            mortar: phase(
                m.mortar.e_gpa,
                m.mortar.nu,
                Some(m.mortar.strength_mpa),
                1.0,
                1.0,
                m.mortar.density_kg_m3,
                m.mortar.gf_n_per_m,
            ),
            itz: phase(
                m.itz.e_gpa,
                m.itz.nu,
                Some(m.itz.strength_mpa),
                1.0,
                m.itz.diffusivity_ratio,
                m.itz.density_kg_m3,
                m.itz.gf_n_per_m,
            ),
            aggregate: phase(
                m.aggregate.e_gpa,
                m.aggregate.nu,
                None,
                0.0,
                m.aggregate.diffusivity_ratio,
                m.aggregate.density_kg_m3,
                0.0,
            ),
        };
        let (n, mech) = (&s.numerics, &s.mechanics);
        let (shape, radius_m) = match s.geometry.shape {
            ShapeKind::Disk => (Shape::Disk, 0.5 * M_PER_MM * s.geometry.diameter_mm),
            ShapeKind::Strip => (
                Shape::Strip(StripConfig {
                    length_m: M_PER_MM * s.strip.length_mm,
                    width_m: M_PER_MM * s.strip.width_mm,
                    grip_m: M_PER_MM * s.strip.grip_mm,
                    weak_zone_m: M_PER_MM * s.strip.weak_zone_mm,
                    weak_strength_ratio: s.strip.weak_strength_ratio,
                }),
                0.5 * M_PER_MM * s.strip.length_mm,
            ),
            ShapeKind::Ring => (
                Shape::Ring {
                    core_radius_m: 0.5 * M_PER_MM * s.ring.core_diameter_mm,
                    core_surface: s.ring.core_surface,
                    core_contact: s.ring.core_contact,
                },
                0.5 * M_PER_MM * s.geometry.diameter_mm,
            ),
        };
        SimulationConfig {
            effects: Effects::from_list(&s.effects),
            shape,
            radius_m,
            dx_m: M_PER_MM * s.geometry.dx_mm,
            lattice_angle_rad: s.geometry.lattice_angle_deg.to_radians(),
            jitter_fraction: s.geometry.jitter,
            h_over_dx: s.geometry.h_over_dx,
            kernel: n.kernel,
            meso: MesoConfig {
                pa: s.aggregates.pa,
                d_min: M_PER_MM * s.aggregates.d_min_mm,
                d_max: M_PER_MM * s.aggregates.d_max_mm,
                seed: s.seed,
                max_attempts: s.aggregates.max_attempts,
            },
            materials,
            itz_thickness_m: M_PER_MM * s.materials.itz.thickness_mm,
            humidity_field: s.drying.field,
            h0: s.drying.h0,
            h_boundary: s.drying.h_boundary,
            environment: self.environment(),
            irreversible_shrinkage: s.drying.irreversible_fraction,
            t_end_s: s.drying.t_end_days * SECONDS_PER_DAY,
            dh_m2_per_s: s.drying.dh_m2_per_s,
            alpha: s.drying.alpha,
            diffusion: DiffusionOptions {
                operator: n.diffusion_operator,
                boundary: n.boundary,
                integrator: n.integrator,
                cg_tolerance: n.cg_tolerance,
                cg_max_iterations: n.cg_max_iterations as usize,
                kernel_correction: n.kernel_correction,
                surface: match s.drying.surface_factor_m_per_s {
                    None => SurfaceExchange::Held,
                    Some(f) => SurfaceExchange::Exchange { factor_m_per_s: f },
                },
                diffusivity: match s.drying.diffusivity_model {
                    DiffusivityKind::Constant => DiffusivityModel::Constant,
                    DiffusivityKind::BazantNajjar => DiffusivityModel::BazantNajjar {
                        alpha0: s.drying.diffusivity_alpha0,
                        h_c: s.drying.diffusivity_h_c,
                        n: s.drying.diffusivity_n,
                    },
                },
                wetting_ratio: s.drying.wetting_diffusivity_ratio,
                picard_tolerance: n.picard_tolerance,
                picard_max_iterations: n.picard_max_iterations as usize,
            },
            time: TimeStepping {
                fixed_dt_s: n.dt_s,
                dt_initial_s: n.dt_initial_s,
                dt_growth: n.dt_growth,
                dt_max_s: n.dt_max_s,
                steps_per_period: s.environment.steps_per_period as usize,
            },
            mechanics: MechanicsOptions {
                solver: mech.solver,
                plane: mech.plane,
                tolerance: mech.tolerance,
                max_iterations: mech.max_iterations as usize,
                hourglass: mech.hourglass,
                interface_strain: mech.interface_strain,
                coarse_blocks: mech.coarse_blocks as usize,
                coarse_space: mech.coarse_space,
                step_start: mech.step_start,
                strain_tolerance: mech.strain_tolerance,
                round_iterations: mech.round_iterations as usize,
                viscosity_alpha: mech.viscosity_alpha,
                viscosity_beta: mech.viscosity_beta,
                artificial_stress: mech.artificial_stress,
                artificial_stress_exponent: mech.artificial_stress_exponent as i32,
            },
            failure: FailureOptions {
                band: s.cracks.failure_band,
                max_rounds: s.cracks.max_rounds as usize,
                scope: match s.cracks.failure_radius_mm {
                    None => FailureScope::Scene,
                    Some(mm) => FailureScope::Within { radius_m: mm * 1e-3 },
                },
            },
            fracture: FractureConfig {
                model: s.cracks.model,
                teeth: s.cracks.teeth as usize,
                softening: s.cracks.softening,
                max_tooth_drop: s.cracks.max_tooth_drop,
                band: match s.cracks.band_cell_mm {
                    None => Band::Particle,
                    Some(mm) => Band::Cells(CellBand { spacing_m: M_PER_MM * mm, width: s.cracks.band_cell_width }),
                },
                scatter: StrengthScatter {
                    cov: s.cracks.strength_cov,
                    correlation_m: M_PER_MM * s.cracks.strength_correlation_mm,
                },
            },
            crack_adjacency_m: M_PER_MM * s.cracks.adjacency_mm,
            min_crack_length_m: M_PER_MM * s.cracks.min_length_mm,
            min_crack_opening_m: M_PER_UM * s.cracks.min_opening_um,
            dominant_crack_length_m: M_PER_MM * s.cracks.dominant_length_mm,
            ageing: Ageing { start_age_days: s.drying.start_age_days, cement_s: s.ageing.cement_s },
            creep: CreepConfig {
                model: s.creep.model,
                basic: BasicCreep { fcm_mpa: s.creep.fcm_mpa },
                aging_coefficient: s.creep.aging_coefficient,
                retardation_days: s.creep.retardation_times_days.clone(),
            },
        }
    }
}

impl Preset {
    /// The environment of `[environment]` (`None`: held at `drying.h_boundary`, the seed's).
    fn environment(&self) -> Option<Environment> {
        let e = &self.scene.environment;
        match e.kind {
            EnvironmentKind::Constant => e.humidity.map(|humidity| Environment::Constant { humidity }),
            EnvironmentKind::Tidal => Some(Environment::Tidal(Tide {
                period_s: e.period_h * 3600.0,
                wet_fraction: e.wet_fraction,
                humidity_wet: e.humidity_wet,
                humidity_dry: e.humidity_dry,
                phase: e.phase,
            })),
            EnvironmentKind::Table => self.environment_record.clone().map(Environment::Table),
        }
    }
}

/// Reads a measured record, `time_days,humidity` per row (a header line of other words and
/// lines starting with `#` are skipped); every problem names the file and the line.
pub fn read_humidity_record(path: &Path, as_given: &str) -> Result<HumidityRecord, PresetError> {
    let key = "environment.file".to_string();
    let at = |line: usize, message: String| PresetError::Invalid {
        key: key.clone(),
        message: format!("\"{as_given}\" ({}), line {line}: {message}", path.display()),
    };
    let text = std::fs::read_to_string(path).map_err(|e| PresetError::Invalid {
        key: key.clone(),
        message: format!("cannot read \"{as_given}\" ({}): {e}", path.display()),
    })?;
    let mut record = HumidityRecord { times_s: Vec::new(), humidity: Vec::new() };
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        let numbers: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        if record.times_s.is_empty() && numbers.iter().all(Option::is_none) {
            continue; // the header
        }
        let (Some(Some(days)), Some(Some(h)), 2) = (numbers.first(), numbers.get(1), fields.len()) else {
            return Err(at(line, format!("expected `time_days,humidity`, two numbers, got `{row}`")));
        };
        if !days.is_finite() || *days < 0.0 {
            return Err(at(line, format!("time {days} days (allowed: 0 ≤ time_days, finite)")));
        }
        if !(*h > 0.0 && *h <= 1.0) {
            return Err(at(line, format!("humidity {h} (allowed: 0 < humidity ≤ 1)")));
        }
        let t = days * SECONDS_PER_DAY;
        if let Some(&last) = record.times_s.last() {
            if t < last {
                return Err(at(
                    line,
                    format!(
                        "time {days} days is before the row above's {} days (allowed: times that do not \
                         decrease; two rows at one time are a jump)",
                        keys::number(last / SECONDS_PER_DAY)
                    ),
                ));
            }
        }
        record.times_s.push(t);
        record.humidity.push(*h);
    }
    if record.times_s.is_empty() {
        return Err(PresetError::Invalid {
            key,
            message: format!("\"{as_given}\" ({}) holds no `time_days,humidity` row", path.display()),
        });
    }
    Ok(record)
}

/// The solver's set-up error in the preset's words: which key to change, and to what.
pub fn explain_setup_error(error: &SetupError) -> String {
    match error {
        SetupError::Meso(MesoError::Unreachable { pa, d_min, d_max, attempts, count, reached }) => format!(
            "aggregates.pa = {pa} cannot be reached with d = {}–{} mm: after {attempts} placement attempts the \
             {count} aggregates cover an area fraction of {reached:.4} (allowed: a pa these sizes can pack, or \
             raise aggregates.max_attempts)",
            d_min / M_PER_MM,
            d_max / M_PER_MM
        ),
        SetupError::Diffusion(DiffusionError::ExplicitStepTooLarge { dt_s, .. }) => {
            format!("numerics.dt_s = {}: {error}", keys::number(*dt_s))
        }
        SetupError::Diffusion(DiffusionError::UnsupportedBoundary { .. }) => {
            format!("numerics.boundary: {error}")
        }
        SetupError::Diffusion(DiffusionError::UnsupportedSurface) => format!("drying.surface_factor_m_per_s: {error}"),
        SetupError::Softening { phase, source } => format!("materials.{phase}.gf_n_per_m: {source}"),
        SetupError::Invalid(_) => format!("geometry: {error}"),
    }
}

/// Every key with its allowed values, default and meaning, for `workbench keys`.
pub fn key_table() -> Vec<KeyRow> {
    let defaults = Scene::default().values();
    keys::KEYS
        .iter()
        .map(|k| KeyRow {
            key: k.path,
            allowed: k.range.to_string(),
            default: defaults.get(k.path).map_or_else(|| "(unset)".to_string(), keys::show),
            help: k.help,
        })
        .collect()
}

/// One line of `workbench keys`.
#[derive(Clone, Debug)]
pub struct KeyRow {
    pub key: &'static str,
    pub allowed: String,
    pub default: String,
    pub help: &'static str,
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

    /// The key table and the typed schema describe the same keys: every serialised field of
    /// the defaults has a line in `KEYS`, and every line not marked optional is a field.
    #[test]
    fn key_table_matches_the_schema() {
        let defaults = Scene::default().values();
        for path in defaults.keys() {
            assert!(keys::find(path).is_some(), "field {path} has no line in KEYS");
        }
        for k in keys::KEYS {
            assert_eq!(defaults.contains_key(k.path), !k.optional, "KEYS line {} vs the schema", k.path);
        }
        // Every default lies in its own range.
        let mut table = Table::new();
        for (k, v) in &defaults {
            set_path(&mut table, k, v.clone()).unwrap();
        }
        validate::check_leaves(&table).unwrap();
    }
}
