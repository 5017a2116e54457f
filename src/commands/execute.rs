//! One run as the command line asks for it: the preset, the observers it wants (recording,
//! summary, exports, picture, progress) and the closing report.

use std::path::PathBuf;

use anyhow::Result;
use toml::Value;

use super::run;
use crate::config::Preset;
use crate::outputs::export::ExportObserver;
use crate::outputs::picture::PictureObserver;
use crate::outputs::progress::ProgressObserver;
use crate::outputs::recording::{RerunObserver, SinkSpec};
use crate::outputs::snapshots::{SnapshotObserver, SnapshotSpec};
use crate::outputs::summary::SummaryObserver;
use crate::outputs::{Observer, RunOutcome};
use crate::solver::units::SECONDS_PER_DAY;

/// What to produce from one run.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub sinks: SinkSpec,
    pub summary: Option<PathBuf>,
    pub export: Option<PathBuf>,
    pub png: Option<PathBuf>,
    /// The tiles and field measures `reproduce` keeps (docs/model.md §16).
    pub snapshots: Option<SnapshotSpec>,
    /// Replace existing outputs.
    pub force: bool,
    /// No progress bar and no report.
    pub quiet: bool,
}

/// `record.every` as a `--set` override, for `--every N`.
pub fn every_override(every: Option<u64>) -> Option<(String, Value)> {
    every.map(|n| ("record.every".to_string(), Value::Integer(n as i64)))
}

/// Runs `preset` with the observers `outputs` asks for; stops at the next step boundary once
/// `stop()` is true. Refuses before running anything if an output would overwrite a file.
pub fn execute(preset: &Preset, outputs: &Outputs, stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    execute_shared(&[(preset, outputs)], stop)
}

/// As [`execute`] for several presets that describe the same run ([`run::same_run`]): one
/// simulation, each preset's outputs written under its own name as its own run would write them.
pub fn execute_shared(runs: &[(&Preset, &Outputs)], stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    let mut lists = Vec::with_capacity(runs.len());
    for (preset, outputs) in runs {
        lists.push(observers_of(preset, outputs)?);
    }
    let mut audiences: Vec<run::Audience> = runs
        .iter()
        .zip(lists.iter_mut())
        .map(|((preset, _), observers)| run::Audience { preset, observers: &mut observers[..] })
        .collect();
    let outcome = run::run_shared(&mut audiences, stop)?;
    for (preset, outputs) in runs {
        if !outputs.quiet {
            report(preset, &outcome, outputs);
        }
    }
    Ok(outcome)
}

/// The observers `outputs` asks for, refusing an output that would overwrite a file.
fn observers_of(preset: &Preset, outputs: &Outputs) -> Result<Vec<Box<dyn Observer>>> {
    if let Some(path) = &outputs.summary {
        if path.exists() && !outputs.force {
            anyhow::bail!("--summary {}: the file exists; pass --force to replace it", path.display());
        }
    }
    let mut observers: Vec<Box<dyn Observer>> = Vec::new();
    if !outputs.sinks.is_empty() {
        observers.push(Box::new(RerunObserver::new(outputs.sinks.clone())?));
    }
    if let Some(path) = &outputs.summary {
        observers.push(Box::new(SummaryObserver::new(path.clone())));
    }
    if let Some(dir) = &outputs.export {
        observers.push(Box::new(ExportObserver::new(dir.clone(), preset.name.clone(), outputs.force)?));
    }
    if let Some(path) = &outputs.png {
        observers.push(Box::new(PictureObserver::new(path.clone(), outputs.force)?));
    }
    if let Some(spec) = &outputs.snapshots {
        observers.push(Box::new(SnapshotObserver::new(spec.clone())));
    }
    observers.push(Box::new(ProgressObserver::new(outputs.quiet)));
    let nothing =
        outputs.sinks.is_empty() && outputs.summary.is_none() && outputs.export.is_none() && outputs.png.is_none();
    if nothing && !outputs.quiet {
        eprintln!("note: no --save, --connect, --spawn, --summary, --export or --png given; the run writes nothing");
    }
    Ok(observers)
}

/// The closing report on stderr: stages, counts, and the final metrics.
pub fn report(preset: &Preset, outcome: &RunOutcome, outputs: &Outputs) {
    let t = &outcome.timing;
    let c = &outcome.counts;
    let m = &outcome.final_metrics;
    let status = outcome.status.word();
    eprintln!(
        "{}: {status} after {} steps, {:.2} of {:.2} days; mean humidity {:.4}",
        preset.name,
        outcome.steps,
        outcome.sim_time_s / SECONDS_PER_DAY,
        preset.scene.drying.t_end_days,
        m.mean_humidity
    );
    eprintln!(
        "  wall {:.2} s: setup {:.2}, diffusion {:.2}, mechanics {:.2}, failure {:.2}, cracks {:.2}, recording/output {:.2}",
        t.total.as_secs_f64(),
        t.setup.as_secs_f64(),
        t.diffusion.as_secs_f64(),
        t.mechanics.as_secs_f64(),
        t.failure.as_secs_f64(),
        t.cracks.as_secs_f64(),
        t.recording.as_secs_f64()
    );
    eprintln!(
        "  {} humidity steps ({} CG iterations); {} equilibria ({} iterations, {:.1} per equilibrium); {} failure checks",
        c.diffusion_steps,
        c.cg_iterations,
        c.mechanics_solves,
        c.mechanics_iterations,
        c.mechanics_iterations as f64 / (c.mechanics_solves.max(1)) as f64,
        c.failure_checks
    );
    if c.axial_corrections > 0 {
        eprintln!("  {} corrections of the axial plane (generalised plane strain)", c.axial_corrections);
    }
    if c.history_steps > 0 || c.modulus_updates > 0 {
        eprintln!(
            "  {} steps of the material's history (creep, ageing), {} rebuilds of the operator for moving moduli",
            c.history_steps, c.modulus_updates
        );
    }
    if let (Some(f), Some(n), Some(l), Some(d)) =
        (m.failed_fraction, m.crack_count, m.crack_length_mm, m.dominant_cracks)
    {
        eprintln!("  cracks: {n} (total {l:.1} mm, {d} dominant); failed fraction {:.4}", f);
    }
    if let Some(s) = m.max_principal_stress_mpa {
        eprintln!("  max principal stress {s:.2} MPa");
    }
    for w in &outcome.warnings {
        eprintln!("  warning: {w}");
    }
    for (label, path) in [
        ("recording", &outputs.sinks.save),
        ("summary", &outputs.summary),
        ("export", &outputs.export),
        ("picture", &outputs.png),
    ] {
        if let Some(p) = path {
            eprintln!("  {label}: {}", p.display());
        }
    }
}
