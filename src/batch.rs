//! `workbench run-all`: every scheme of the seed's Table 2 (A1–D4) in one go, each to its own
//! recording, summary and picture, with a markdown table of the final crack metrics and the
//! wall time of each run.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use toml::Value;

use crate::app::{self, Outputs};
use crate::preset::{self, Preset};
use crate::recording::SinkSpec;
use crate::run::{RunOutcome, RunStatus};

/// The 16 schemes, in table order.
pub fn schemes() -> Vec<String> {
    ["A", "B", "C", "D"].iter().flat_map(|s| (1..=4).map(move |i| format!("{s}{i}"))).collect()
}

#[derive(Clone, Debug)]
pub struct BatchRequest {
    pub presets_dir: PathBuf,
    pub out_dir: PathBuf,
    pub overrides: Vec<(String, Value)>,
    /// Only these schemes (default: all 16).
    pub only: Vec<String>,
    pub force: bool,
    pub quiet: bool,
}

/// Runs the schemes one after the other; stops (finishing the current run's files) once
/// `stop()` is true. Returns each scheme's outcome.
pub fn run_all(request: &BatchRequest, stop: &dyn Fn() -> bool) -> Result<Vec<(String, RunOutcome)>> {
    let names = if request.only.is_empty() { schemes() } else { request.only.clone() };
    std::fs::create_dir_all(&request.out_dir)
        .with_context(|| format!("--out {}: cannot create the directory", request.out_dir.display()))?;
    let table = request.out_dir.join("run-all.md");
    if table.exists() && !request.force {
        anyhow::bail!("{} exists; pass --force to replace the batch's outputs", table.display());
    }
    // Load every preset first, so a bad one stops the batch before hours of work.
    let presets: Vec<Preset> = names
        .iter()
        .map(|n| {
            let path = preset::locate(n, &request.presets_dir)?;
            Ok(Preset::load(&path, &request.overrides)?)
        })
        .collect::<Result<_>>()?;
    let started = Instant::now();
    let mut results = Vec::new();
    for (k, preset) in presets.iter().enumerate() {
        if stop() {
            break;
        }
        let file = |ext: &str| request.out_dir.join(format!("{}.{ext}", preset.name));
        let outputs = Outputs {
            sinks: SinkSpec { save: Some(file("rrd")), force: request.force, ..Default::default() },
            summary: Some(file("json")),
            png: Some(file("png")),
            force: request.force,
            quiet: true,
            ..Default::default()
        };
        let outcome = app::execute(preset, &outputs, stop).with_context(|| format!("scheme {}", preset.name))?;
        if !request.quiet {
            let m = &outcome.final_metrics;
            eprintln!(
                "[{:>2}/{}] {:<3} {:>6.1} s  failed {:>5.2} %  {:>3} cracks  {:>6.0} mm  {:>2} dominant{}",
                k + 1,
                presets.len(),
                preset.name,
                outcome.timing.total.as_secs_f64(),
                m.failed_fraction.unwrap_or(0.0) * 100.0,
                m.crack_count.unwrap_or(0),
                m.crack_length_mm.unwrap_or(0.0),
                m.dominant_cracks.unwrap_or(0),
                if outcome.status == RunStatus::Interrupted { "  (interrupted)" } else { "" }
            );
        }
        results.push((preset.name.clone(), outcome));
    }
    let md = markdown(&presets, &results, started.elapsed().as_secs_f64());
    crate::export::write_atomically(&table, md.as_bytes())?;
    if !request.quiet {
        eprintln!(
            "run-all: {} runs in {:.0} s; table in {}",
            results.len(),
            started.elapsed().as_secs_f64(),
            table.display()
        );
    }
    Ok(results)
}

fn markdown(presets: &[Preset], results: &[(String, RunOutcome)], wall_s: f64) -> String {
    let mut md = format!("# All schemes ({} runs, {:.0} s)\n\n", results.len(), wall_s);
    md.push_str("| scheme | varies | particles failed (%) | cracks | crack length (mm) | dominant | steps | equilibria | wall (s) |\n");
    md.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (name, o) in results {
        let description = presets.iter().find(|p| &p.name == name).map(|p| p.description.as_str()).unwrap_or("");
        let m = &o.final_metrics;
        let _ = writeln!(
            md,
            "| {name} | {description} | {:.2} | {} | {:.0} | {} | {} | {} | {:.1} |",
            m.failed_fraction.unwrap_or(0.0) * 100.0,
            m.crack_count.unwrap_or(0),
            m.crack_length_mm.unwrap_or(0.0),
            m.dominant_cracks.unwrap_or(0),
            o.steps,
            o.counts.mechanics_solves,
            o.timing.total.as_secs_f64()
        );
    }
    md
}
