//! The run summary `--summary FILE.json` (docs/model.md §15).

use std::path::PathBuf;

use anyhow::Result;
use serde::Serialize;
use serde_json::{json, Map, Value};

use super::atomic::write_atomically;
use super::{Observer, RunOutcome};
use crate::config::Preset;
use crate::solver::diffusion::SurfaceExchange;
use crate::solver::meso::Phase;
use crate::solver::{Simulation, StepMetrics};

/// One recorded step (docs/model.md §15 `steps`); metrics of effects the scene does not compute are left out.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryStep {
    pub step: u64,
    pub sim_time_s: f64,
    pub mean_humidity: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment_humidity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_count: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_length_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_spanning_tree_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dominant_cracks: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_principal_stress_mpa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_axial_stress_mpa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axial_crack_share: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub youngs_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strength_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modulus_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damaged_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dissipated_energy_j_per_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cracked_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_width_mean_um: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_width_max_um: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radial_surface_share: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice_axis_share: Option<f64>,
    /// Equilibria of the step, their iterations, and the worst relative residual.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub equilibria: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mechanics_iterations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_residual: Option<f64>,
}

impl From<&StepMetrics> for SummaryStep {
    fn from(m: &StepMetrics) -> Self {
        SummaryStep {
            step: m.step,
            sim_time_s: m.sim_time_s,
            mean_humidity: m.mean_humidity,
            environment_humidity: m.environment_humidity,
            failed_fraction: m.failed_fraction,
            crack_count: m.crack_count,
            crack_length_mm: m.crack_length_mm,
            crack_spanning_tree_mm: m.crack_spanning_tree_mm,
            dominant_cracks: m.dominant_cracks,
            max_principal_stress_mpa: m.max_principal_stress_mpa,
            max_axial_stress_mpa: m.max_axial_stress_mpa,
            axial_crack_share: m.axial_crack_share,
            youngs_factor: m.youngs_factor,
            strength_factor: m.strength_factor,
            modulus_factor: m.modulus_factor,
            damaged_fraction: m.damaged_fraction,
            dissipated_energy_j_per_m: m.dissipated_energy_j_per_m,
            cracked_fraction: m.cracked_fraction,
            crack_width_mean_um: m.crack_width_mean_um,
            crack_width_max_um: m.crack_width_max_um,
            radial_surface_share: m.radial_surface_share,
            lattice_axis_share: m.lattice_axis_share,
            equilibria: m.equilibria,
            mechanics_iterations: m.mechanics_iterations,
            worst_residual: m.worst_residual,
        }
    }
}

/// Collects the recorded steps and writes the JSON at the end of the run.
pub struct SummaryObserver {
    path: PathBuf,
    head: Map<String, Value>,
    steps: Vec<SummaryStep>,
}

impl SummaryObserver {
    pub fn new(path: PathBuf) -> Self {
        SummaryObserver { path, head: Map::new(), steps: Vec::new() }
    }
}

/// The TOML values of a preset as JSON.
fn parameters_json(preset: &Preset) -> Value {
    let mut map = Map::new();
    for (k, v) in &preset.values() {
        map.insert(k.clone(), serde_json::to_value(v).unwrap_or(Value::Null));
    }
    Value::Object(map)
}

impl Observer for SummaryObserver {
    fn start(&mut self, preset: &Preset, sim: &Simulation) -> Result<()> {
        let counts = sim.phase_counts();
        let n = sim.particles().n_real;
        let meso = sim.meso();
        self.head.insert("preset".into(), json!(preset.name));
        self.head.insert("description".into(), json!(preset.description()));
        self.head.insert("effects".into(), json!(sim.config().effects.list()));
        self.head.insert("parameters".into(), parameters_json(preset));
        self.head.insert(
            "particles".into(),
            json!({
                "total": n,
                "boundary": sim.particles().n_boundary(),
                "mortar": counts[Phase::Mortar.index()],
                "itz": counts[Phase::Itz.index()],
                "aggregate": counts[Phase::Aggregate.index()],
            }),
        );
        // The surface: held, or exchanging with the Biot number f R / D of the mortar
        // (docs/model.md §4.1), and the environment's humidity range.
        let config = sim.config();
        let (env_lo, env_hi) = config.resolved_environment().range();
        let surface = match config.diffusion.surface {
            SurfaceExchange::Held => json!({ "exchange": "held" }),
            SurfaceExchange::Exchange { factor_m_per_s } => json!({
                "exchange": "robin",
                "factor_m_per_s": factor_m_per_s,
                "biot_number": factor_m_per_s * config.radius_m / config.dh_m2_per_s,
            }),
        };
        self.head.insert("surface".into(), surface);
        self.head.insert(
            "environment".into(),
            json!({ "kind": preset.scene.environment.kind, "humidity_min": env_lo, "humidity_max": env_hi }),
        );
        self.head.insert(
            "aggregates".into(),
            json!({
                "count": meso.aggregates.len(),
                "area_fraction": meso.area_fraction,
                "particle_fraction": counts[Phase::Aggregate.index()] as f64 / n as f64,
                "placement_attempts": meso.attempts,
            }),
        );
        Ok(())
    }

    fn record(&mut self, _sim: &Simulation, metrics: &StepMetrics) -> Result<()> {
        self.steps.push(metrics.into());
        Ok(())
    }

    fn finish(&mut self, sim: &Simulation, outcome: &RunOutcome) -> Result<()> {
        let t = &outcome.timing;
        let c = &outcome.counts;
        let mut doc = self.head.clone();
        doc.insert("status".into(), json!(outcome.status.word()));
        doc.insert("steps".into(), serde_json::to_value(&self.steps)?);
        // The final crack pattern's shape: directions against the lattice, surface and
        // through-cracks (docs/model.md §7.6).
        if let Some(shape) = sim.crack_shape_cached() {
            doc.insert(
                "crack_shape".into(),
                json!({
                    "lattice_angle_deg": sim.particles().frame.angle_rad().to_degrees(),
                    "bin_deg": crate::solver::crack_measures::BIN_DEG,
                    "interior_mortar_skeleton_mm": shape.orientation_m.iter().map(|m| m * 1e3).collect::<Vec<_>>(),
                    "on_lattice_axes": shape.on_lattice_axes,
                    "surface_cracks": shape.surface_cracks,
                    "radial_surface_cracks": shape.radial_surface_cracks,
                    "surface_to_aggregate_cracks": shape.surface_to_aggregate_cracks,
                    "dominant_cracks": shape.dominant_cracks,
                    "dominant_touching_itz": shape.dominant_touching_itz,
                    "dominant_skeleton_mm": shape.dominant_skeleton_m * 1e3,
                    "ring_through_cracks": shape.crossing_cracks,
                }),
            );
        }
        doc.insert(
            "timing".into(),
            json!({
                "setup": t.setup.as_secs_f64(),
                "diffusion": t.diffusion.as_secs_f64(),
                "mechanics": t.mechanics.as_secs_f64(),
                "failure": t.failure.as_secs_f64(),
                "cracks": t.cracks.as_secs_f64(),
                "recording": t.recording.as_secs_f64(),
                "total": t.total.as_secs_f64(),
            }),
        );
        doc.insert(
            "counts".into(),
            json!({
                "steps": outcome.steps,
                "diffusion_steps": c.diffusion_steps,
                "cg_iterations": c.cg_iterations,
                "humidity_solves": c.humidity_solves,
                "mechanics_solves": c.mechanics_solves,
                "mechanics_iterations": c.mechanics_iterations,
                "axial_corrections": c.axial_corrections,
                "history_steps": c.history_steps,
                "modulus_updates": c.modulus_updates,
                "failure_checks": c.failure_checks,
                "crack_analyses": c.crack_analyses,
            }),
        );
        doc.insert("warnings".into(), json!(outcome.warnings));
        let text = serde_json::to_string_pretty(&Value::Object(doc))?;
        write_atomically(&self.path, text.as_bytes())
    }
}
