//! The one validation pass of a preset: every key known, of its type and in its range (against
//! [`super::keys::KEYS`]), then the rules between keys, on the typed [`Scene`]. Every message
//! names the key, the value and what is allowed.

use toml::{Table, Value};

use super::keys::{self, number, quoted, show, KeyInfo, Range, KEYS};
use super::schema::Scene;
use super::schema::{DiffusivityKind, EnvironmentKind, ShapeKind};
use super::PresetError;
use crate::solver::band_cells::CellWidth;
use crate::solver::creep::{BasicCreep, CreepModel, KelvinChain};
use crate::solver::diffusion::{BoundaryTreatment, DiffusionOperator, Integrator};
use crate::solver::fracture::{CrackModel, NO_DROP_CAP};
use crate::solver::mechanics::{MechanicsSolverKind, Plane};
use crate::solver::{CoreContact, Effect};

/// Flattens a table into dotted leaf paths (arrays are leaves).
pub fn flatten(prefix: &str, table: &Table, out: &mut Vec<(String, Value)>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(t) => flatten(&path, t, out),
            other => out.push((path, other.clone())),
        }
    }
}

/// Checks every leaf of the merged table: known key, right type, in range.
pub fn check_leaves(merged: &Table) -> Result<(), PresetError> {
    let mut leaves = Vec::new();
    flatten("", merged, &mut leaves);
    for (path, value) in leaves {
        let Some(info) = keys::find(&path) else {
            return Err(PresetError::UnknownKey { hint: hint_for(&path), key: path });
        };
        check_value(&path, info, &value)?;
    }
    Ok(())
}

/// Checks one leaf value against its key's range.
fn check_value(key: &str, info: &KeyInfo, v: &Value) -> Result<(), PresetError> {
    let wrong = |expected: String| PresetError::WrongType { key: key.to_string(), value: show(v), expected };
    let out_of_range =
        || PresetError::OutOfRange { key: key.to_string(), value: show(v), allowed: info.range.to_string() };
    match info.range {
        Range::Real { min, max, open_min, open_max } => {
            let x = match v {
                Value::Float(x) => *x,
                Value::Integer(i) => *i as f64,
                _ => return Err(wrong(format!("a number ({})", info.range))),
            };
            let above_min = if open_min { x > min } else { x >= min };
            let below_max = if open_max { x < max } else { x <= max };
            if !x.is_finite() || !above_min || !below_max {
                return Err(out_of_range());
            }
        }
        Range::Integer { min, max } => {
            let Value::Integer(i) = v else { return Err(wrong(format!("an integer ({})", info.range))) };
            if *i < min || *i > max {
                return Err(out_of_range());
            }
        }
        Range::Bool => {
            if !v.is_bool() {
                return Err(wrong("true or false".into()));
            }
        }
        Range::Text => {
            if !v.is_str() {
                return Err(wrong(info.range.to_string()));
            }
        }
        Range::OneOf(names) => {
            let Value::String(s) = v else { return Err(wrong(info.range.to_string())) };
            if !names().contains(&s.as_str()) {
                return Err(out_of_range());
            }
        }
        Range::Reals { min, max, max_len } => {
            let Value::Array(items) = v else { return Err(wrong(info.range.to_string())) };
            if items.is_empty() || items.len() > max_len {
                return Err(out_of_range());
            }
            for item in items {
                let x = match item {
                    Value::Float(x) => *x,
                    Value::Integer(i) => *i as f64,
                    _ => return Err(wrong(info.range.to_string())),
                };
                if !(x.is_finite() && x > min && x <= max) {
                    return Err(out_of_range());
                }
            }
        }
        Range::ListOf(names) => {
            let Value::Array(items) = v else { return Err(wrong(info.range.to_string())) };
            let mut seen = Vec::new();
            for item in items {
                let Value::String(s) = item else { return Err(wrong(info.range.to_string())) };
                if !names().contains(&s.as_str()) || seen.contains(s) {
                    return Err(out_of_range());
                }
                seen.push(s.clone());
            }
        }
    }
    Ok(())
}

/// Suggests the known keys under the same section, for an unknown-key message.
fn hint_for(key: &str) -> String {
    let section_of = |path: &'static str| path.rsplit_once('.').map(|(s, _)| s).unwrap_or("");
    let section = key.rsplit_once('.').map(|(s, _)| s).unwrap_or("");
    let siblings: Vec<&str> = KEYS.iter().filter(|k| section_of(k.path) == section).map(|k| k.path).collect();
    if siblings.is_empty() {
        let mut sections: Vec<&str> = KEYS.iter().filter_map(|k| k.path.split_once('.').map(|(a, _)| a)).collect();
        sections.dedup();
        format!(" (known sections: {})", sections.join(", "))
    } else {
        format!(" (known keys here: {})", siblings.join(", "))
    }
}

/// A cross-key error naming `key`.
fn invalid(key: &str, message: String) -> Result<(), PresetError> {
    Err(PresetError::Invalid { key: key.into(), message })
}

/// Relations between keys that a single range cannot express.
pub fn check_consistency(scene: &Scene) -> Result<(), PresetError> {
    let effects = &scene.effects;
    if effects.is_empty() {
        let all = quoted(keys::variant_names::<Effect>());
        return invalid("effects", format!("must name at least one effect (allowed: {all})"));
    }
    let has = |e: Effect| effects.contains(&e);
    for (effect, needs, why) in [
        (Effect::Shrinkage, Effect::Diffusion, "the humidity drives it"),
        (Effect::Cracking, Effect::Shrinkage, "the stress drives it"),
        (Effect::Creep, Effect::Shrinkage, "it relaxes the shrinkage stress"),
        (Effect::Ageing, Effect::Shrinkage, "it stiffens what the stress acts on"),
    ] {
        if has(effect) && !has(needs) {
            let (e, n) = (keys::name_of(&effect), keys::name_of(&needs));
            return invalid("effects", format!("\"{e}\" needs \"{n}\" ({why})"));
        }
    }
    check_environment(scene)?;
    let a = &scene.aggregates;
    let diameter = scene.geometry.diameter_mm;
    if a.d_min_mm > a.d_max_mm {
        return invalid(
            "aggregates.d_min_mm",
            format!(
                "= {} exceeds aggregates.d_max_mm = {} (allowed: d_min_mm ≤ d_max_mm)",
                number(a.d_min_mm),
                number(a.d_max_mm)
            ),
        );
    }
    if a.pa > 0.0 && a.d_max_mm >= diameter {
        return invalid(
            "aggregates.d_max_mm",
            format!(
                "= {} does not fit in the disk (allowed: below geometry.diameter_mm = {})",
                number(a.d_max_mm),
                number(diameter)
            ),
        );
    }
    let itz = scene.materials.itz.thickness_mm;
    if a.pa > 0.0 && itz > 0.5 * a.d_min_mm {
        return invalid(
            "materials.itz.thickness_mm",
            format!(
                "= {} is thicker than the smallest aggregate's radius (allowed: 0 < thickness_mm ≤ aggregates.d_min_mm / 2 = {})",
                number(itz),
                number(0.5 * a.d_min_mm)
            ),
        );
    }
    // Fewer than eight spacings across the disk leave no interior to speak of.
    const MIN_SPACINGS_ACROSS: f64 = 8.0;
    let dx = scene.geometry.dx_mm;
    if scene.geometry.shape == ShapeKind::Strip {
        check_strip(scene)?;
    } else if scene.geometry.shape == ShapeKind::Ring {
        check_ring(scene)?;
    }
    if scene.geometry.shape != ShapeKind::Strip && dx > diameter / MIN_SPACINGS_ACROSS {
        return invalid(
            "geometry.dx_mm",
            format!(
                "= {} leaves too few particles (allowed: ≤ geometry.diameter_mm / 8 = {})",
                number(dx),
                number(diameter / MIN_SPACINGS_ACROSS)
            ),
        );
    }
    let d = &scene.drying;
    if d.h_boundary > d.h0 {
        return invalid(
            "drying.h_boundary",
            format!("= {} is above drying.h0 = {} (allowed: 0 ≤ h_boundary ≤ h0)", number(d.h_boundary), number(d.h0)),
        );
    }
    if scene.cracks.model == CrackModel::CrackBand && scene.mechanics.solver != MechanicsSolverKind::TotalLagrangianCg {
        return invalid(
            "cracks.model",
            "= \"crack_band\" (the default) needs mechanics.solver = \"total_lagrangian_cg\" (its damaged pairs are defined for that operator); with mechanics.solver = \"dynamic_relaxation\" set cracks.model = \"strength\" (allowed there: \"strength\")".into(),
        );
    }
    if scene.cracks.model == CrackModel::Strength && scene.cracks.min_opening_um > 0.0 {
        return invalid(
            "cracks.min_opening_um",
            format!(
                "= {} reads the crack band's openings; the seed's law (cracks.model = \"strength\") has none (allowed with it: 0)",
                number(scene.cracks.min_opening_um)
            ),
        );
    }
    if let (CrackModel::Strength, Some(mm)) = (scene.cracks.model, scene.cracks.band_cell_mm) {
        return invalid(
            "cracks.band_cell_mm",
            format!(
                "= {} shares the crack band's damage over cells; the seed's law (cracks.model = \"strength\") has no band (allowed with it: unset)",
                number(mm)
            ),
        );
    }
    if scene.cracks.band_cell_width == CellWidth::CrackShare && scene.cracks.band_cell_mm.is_none() {
        return invalid(
            "cracks.band_cell_width",
            "= \"crack_share\" sets the width of the band's cells, and cracks.band_cell_mm is unset: every particle is its own band (allowed without cells: \"normal_spread\", the default; or set cracks.band_cell_mm)".to_string(),
        );
    }
    if scene.cracks.model == CrackModel::Strength && scene.cracks.max_tooth_drop != NO_DROP_CAP {
        return invalid(
            "cracks.max_tooth_drop",
            format!(
                "= {} caps the crack band's saw-tooth drops; the seed's law (cracks.model = \"strength\") has one tooth (allowed with it: 1)",
                number(scene.cracks.max_tooth_drop)
            ),
        );
    }
    let history = has(Effect::Creep) || has(Effect::Ageing);
    if history && scene.mechanics.solver != MechanicsSolverKind::TotalLagrangianCg {
        return invalid(
            "effects",
            "\"creep\" and \"ageing\" need mechanics.solver = \"total_lagrangian_cg\" (the history is an eigenstress of its operator; docs/model.md §5.2)".into(),
        );
    }
    if has(Effect::Creep) && scene.creep.model == CreepModel::KelvinChain {
        let basic = BasicCreep { fcm_mpa: scene.creep.fcm_mpa };
        if let Err(e) = KelvinChain::fit(basic, scene.drying.start_age_days, &scene.creep.retardation_times_days) {
            let message = e.to_string();
            let message = message.strip_prefix("creep.retardation_times_days: ").unwrap_or(&message).to_string();
            return invalid("creep.retardation_times_days", format!("= {message}"));
        }
    }
    if scene.mechanics.plane == Plane::GeneralizedPlaneStrain
        && scene.mechanics.solver != MechanicsSolverKind::TotalLagrangianCg
    {
        return invalid(
            "mechanics.plane",
            "= \"generalized_plane_strain\" needs mechanics.solver = \"total_lagrangian_cg\" (the seed's rate formulation has no σ_zz to balance); with mechanics.solver = \"dynamic_relaxation\" allowed: \"plane_strain\"".into(),
        );
    }
    let n = &scene.numerics;
    if n.dt_initial_s > n.dt_max_s {
        return invalid(
            "numerics.dt_initial_s",
            format!("= {} exceeds numerics.dt_max_s = {}", number(n.dt_initial_s), number(n.dt_max_s)),
        );
    }
    let two_step = n.diffusion_operator == DiffusionOperator::TwoStep;
    if two_step && n.boundary == BoundaryTreatment::GhostWall {
        return invalid("numerics.boundary", "\"ghost_wall\" is defined for the single_pass operator only (allowed with two_step: \"ghost_ring\", \"fixed_surface\")".into());
    }
    if two_step && n.boundary == BoundaryTreatment::FixedSurface && n.integrator != Integrator::ExplicitEuler {
        return invalid("numerics.boundary", "\"fixed_surface\" with two_step needs numerics.integrator = \"explicit_euler\" (its truncated stencils are not symmetric, so CG cannot solve them)".into());
    }
    Ok(())
}

/// The strip's own rules (docs/model.md §7.4): a mortar strip with a prescribed uniform
/// humidity, solved by CG with its grips, whose width is a whole number of spacings.
fn check_strip(scene: &Scene) -> Result<(), PresetError> {
    let (st, dx) = (&scene.strip, scene.geometry.dx_mm);
    for (key, value) in
        [("geometry.lattice_angle_deg", scene.geometry.lattice_angle_deg), ("geometry.jitter", scene.geometry.jitter)]
    {
        if value != 0.0 {
            return invalid(
                key,
                format!(
                    "= {}: the strip is cut along its lattice (allowed with geometry.shape = \"strip\": 0)",
                    number(value)
                ),
            );
        }
    }
    if scene.aggregates.pa > 0.0 {
        return invalid(
            "aggregates.pa",
            format!(
                "= {}: a strip holds no aggregates (allowed with geometry.shape = \"strip\": 0)",
                number(scene.aggregates.pa)
            ),
        );
    }
    if scene.effects.contains(&Effect::Diffusion) && !scene.drying.field.is_prescribed() {
        return invalid(
            "drying.field",
            "a strip has no drying surface model (allowed with geometry.shape = \"strip\": \"uniform\", \"step\")"
                .into(),
        );
    }
    if scene.mechanics.solver != MechanicsSolverKind::TotalLagrangianCg {
        return invalid(
            "mechanics.solver",
            "the strip's grips are held by the CG solver only (allowed with geometry.shape = \"strip\": \"total_lagrangian_cg\")".into(),
        );
    }
    // A few rows across, so that the strip has an interior; the width a whole number of rows.
    const MIN_ROWS: f64 = 4.0;
    let rows = st.width_mm / dx;
    if (rows - rows.round()).abs() > 1e-6 * rows || rows.round() < MIN_ROWS {
        return invalid(
            "strip.width_mm",
            format!(
                "= {} is not a whole number of at least {MIN_ROWS} spacings of geometry.dx_mm = {} (allowed: {} × k, k ≥ {MIN_ROWS})",
                number(st.width_mm),
                number(dx),
                number(dx)
            ),
        );
    }
    let room = 0.5 * st.length_mm - st.weak_zone_mm - 2.0 * dx;
    if st.grip_mm > room {
        return invalid(
            "strip.grip_mm",
            format!(
                "= {} leaves no free length (allowed: 0 to strip.length_mm/2 − strip.weak_zone_mm − 2·geometry.dx_mm = {})",
                number(st.grip_mm),
                number(room)
            ),
        );
    }
    Ok(())
}

/// The ring's rules (docs/model.md §7.5): its core is the one inclusion, and both the core and
/// the annulus are a few spacings across.
fn check_ring(scene: &Scene) -> Result<(), PresetError> {
    if scene.aggregates.pa > 0.0 {
        return invalid(
            "aggregates.pa",
            format!(
                "= {}: the ring's core is its only inclusion (allowed with geometry.shape = \"ring\": 0)",
                number(scene.aggregates.pa)
            ),
        );
    }
    // At least this many spacings across the core and through the annulus.
    const MIN_SPACINGS: f64 = 4.0;
    let (core, diameter, dx) = (scene.ring.core_diameter_mm, scene.geometry.diameter_mm, scene.geometry.dx_mm);
    let (lo, hi) = (MIN_SPACINGS * dx, diameter - 2.0 * MIN_SPACINGS * dx);
    if core < lo || core > hi {
        return invalid(
            "ring.core_diameter_mm",
            format!("= {} (allowed: {} to geometry.diameter_mm − 8·dx = {})", number(core), number(lo), number(hi)),
        );
    }
    if scene.ring.core_contact == CoreContact::Sliding
        && scene.mechanics.solver != MechanicsSolverKind::TotalLagrangianCg
    {
        return invalid(
            "ring.core_contact",
            "= \"sliding\" needs mechanics.solver = \"total_lagrangian_cg\" (the core's springs are terms of that operator; allowed with \"dynamic_relaxation\": \"bonded\")".into(),
        );
    }
    Ok(())
}

/// The environment's keys fit its kind and the rest of the scene.
fn check_environment(scene: &Scene) -> Result<(), PresetError> {
    let env = &scene.environment;
    let kind = keys::name_of(&env.kind);
    match (env.kind, &env.file) {
        (EnvironmentKind::Table, None) => {
            return invalid("environment.file", "kind = \"table\" needs a file of `time_days,humidity` rows".into());
        }
        (EnvironmentKind::Constant | EnvironmentKind::Tidal, Some(_)) => {
            return invalid(
                "environment.file",
                format!("is read by kind = \"table\" only (this scene's kind is \"{kind}\")"),
            );
        }
        _ => {}
    }
    if env.humidity.is_some() && env.kind != EnvironmentKind::Constant {
        return invalid(
            "environment.humidity",
            format!("is read by kind = \"constant\" only (this scene's kind is \"{kind}\")"),
        );
    }
    if env.kind != EnvironmentKind::Constant && scene.drying.field.is_prescribed() {
        return invalid(
            "environment.kind",
            "a prescribed drying.field (\"uniform\", \"step\") goes to drying.h_boundary on its own (allowed: kind = \"constant\")".into(),
        );
    }
    let n = &scene.numerics;
    let plain_numerics =
        n.diffusion_operator == DiffusionOperator::SinglePass && n.boundary == BoundaryTreatment::GhostWall;
    for (key, used) in [
        ("drying.surface_factor_m_per_s", scene.drying.surface_factor_m_per_s.is_some()),
        ("drying.diffusivity_model", scene.drying.diffusivity_model != DiffusivityKind::Constant),
        ("drying.wetting_diffusivity_ratio", scene.drying.wetting_diffusivity_ratio != 1.0),
    ] {
        if used && !plain_numerics {
            return invalid(
                key,
                "needs the single-pass operator on the ghost wall (allowed with numerics.diffusion_operator = \
                 \"single_pass\" and numerics.boundary = \"ghost_wall\", the defaults)"
                    .into(),
            );
        }
    }
    Ok(())
}
