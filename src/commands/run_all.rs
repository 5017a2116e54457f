//! `workbench run-all`: every scheme of the seed's Table 2 (A1–D4) in one go, each to its own
//! recording, summary and picture, with a markdown table of the final crack metrics and the
//! wall time of each run.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use toml::Value;

use super::batch::{group_names, run_batch, same_run_groups, Spread};
use super::execute::{self, Outputs};
use crate::config::{self, Preset};
use crate::outputs::atomic::write_atomically;
use crate::outputs::recording::SinkSpec;
use crate::outputs::{RunOutcome, RunStatus};

/// The 16 schemes, in table order.
pub fn schemes() -> Vec<String> {
    ["A", "B", "C", "D"].iter().flat_map(|s| (1..=4).map(move |i| format!("{s}{i}"))).collect()
}

/// What `run-all` runs and where its outputs go.
#[derive(Clone, Debug)]
pub struct BatchRequest {
    pub presets_dir: PathBuf,
    pub out_dir: PathBuf,
    pub overrides: Vec<(String, Value)>,
    /// Only these schemes (default: all 16).
    pub only: Vec<String>,
    pub force: bool,
    pub quiet: bool,
    /// Schemes run at the same time, all sharing the cores (at least 1; `None`: one per core).
    pub jobs: Option<usize>,
}

/// Runs the schemes, `jobs` at a time (sharing the cores); stops (finishing the
/// current runs' files) once `stop()` is true, and starts no new run after an error. Returns
/// each scheme's outcome, in table order.
pub fn run_all(request: &BatchRequest, stop: &(dyn Fn() -> bool + Sync)) -> Result<Vec<(String, RunOutcome)>> {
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
            let path = config::locate(n, &request.presets_dir)?;
            Ok(Preset::load(&path, &request.overrides)?)
        })
        .collect::<Result<_>>()?;
    let started = Instant::now();
    let done = AtomicUsize::new(0);
    let members: Vec<&Preset> = presets.iter().collect();
    // Schemes that describe the same run (the baseline, four times) are simulated once.
    let groups = same_run_groups(&members);
    let (outcomes, spread) = run_batch(
        groups.len(),
        request.jobs,
        stop,
        &|g| run_group(request, &members, &groups[g], stop),
        &|g, outcome| {
            if !request.quiet {
                for &k in &groups[g] {
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    eprintln!("{}", progress_line(n, presets.len(), &presets[k].name, outcome));
                }
            }
        },
    )?;
    let Spread { jobs, threads } = spread;
    let mut per_scheme: Vec<Option<RunOutcome>> = vec![None; presets.len()];
    for (group, outcome) in groups.iter().zip(outcomes) {
        for &k in group {
            per_scheme[k] = outcome.clone();
        }
    }
    // Runs never started (interrupted) are left out.
    let results: Vec<(String, RunOutcome)> =
        presets.iter().zip(per_scheme).filter_map(|(p, o)| Some((p.name.clone(), o?))).collect();
    let shared: Vec<String> = groups.iter().filter(|g| g.len() > 1).map(|g| group_names(&members, g)).collect();
    let md = markdown(&presets, &results, &shared, groups.len(), started.elapsed().as_secs_f64(), jobs, threads);
    write_atomically(&table, md.as_bytes())?;
    if !request.quiet {
        eprintln!(
            "run-all: {} schemes, {} runs, in {:.0} s ({jobs} at a time on {threads} shared thread{}); table in {}",
            results.len(),
            groups.len(),
            started.elapsed().as_secs_f64(),
            if threads == 1 { "" } else { "s" },
            table.display()
        );
    }
    Ok(results)
}

/// The schemes of one group (the same run) to their recordings, summaries and pictures, from
/// one simulation.
fn run_group(
    request: &BatchRequest,
    presets: &[&Preset],
    group: &[usize],
    stop: &dyn Fn() -> bool,
) -> Result<RunOutcome> {
    let outputs: Vec<Outputs> = group
        .iter()
        .map(|&k| {
            let file = |ext: &str| request.out_dir.join(format!("{}.{ext}", presets[k].name));
            Outputs {
                sinks: SinkSpec { save: Some(file("rrd")), force: request.force, ..Default::default() },
                summary: Some(file("json")),
                png: Some(file("png")),
                force: request.force,
                quiet: true,
                ..Default::default()
            }
        })
        .collect();
    let runs: Vec<(&Preset, &Outputs)> = group.iter().map(|&k| presets[k]).zip(&outputs).collect();
    execute::execute_shared(&runs, stop).with_context(|| format!("scheme {}", group_names(presets, group)))
}

fn progress_line(n: usize, of: usize, name: &str, outcome: &RunOutcome) -> String {
    let m = &outcome.final_metrics;
    format!(
        "[{n:>2}/{of}] {name:<3} {:>6.1} s  damaged {:>5.2} %  {:.3} J/m  {:>3} cracks  {:>6.0} mm  {:>2} dominant{}",
        outcome.timing.total.as_secs_f64(),
        m.damaged_fraction.unwrap_or(0.0) * 100.0,
        m.dissipated_energy_j_per_m.unwrap_or(0.0),
        m.crack_count.unwrap_or(0),
        m.crack_length_mm.unwrap_or(0.0),
        m.dominant_cracks.unwrap_or(0),
        if outcome.status == RunStatus::Interrupted { "  (interrupted)" } else { "" }
    )
}

fn markdown(
    presets: &[Preset],
    results: &[(String, RunOutcome)],
    shared: &[String],
    runs: usize,
    wall_s: f64,
    jobs: usize,
    threads: usize,
) -> String {
    let mut md = format!(
        "# All schemes ({} schemes in {runs} runs, {:.0} s; {jobs} at a time on {threads} shared thread{})\n\n",
        results.len(),
        wall_s,
        if threads == 1 { "" } else { "s" }
    );
    for names in shared {
        let _ = writeln!(md, "{names}: the same scene, run once (their rows are that run's).\n");
    }
    // The runs share the cores, so a run's start-to-end time depends on what ran beside it;
    // its equilibria and CG iterations are the cost that does not.
    md.push_str(
        "| scheme | varies | damaged (%) | cracked through (%) | dissipated (J/m) | cracks | crack length (mm) | dominant \
         | steps | equilibria | CG iterations | start to end (s) |\n",
    );
    md.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (name, o) in results {
        let description = presets.iter().find(|p| &p.name == name).map(|p| p.description()).unwrap_or("");
        let m = &o.final_metrics;
        let _ = writeln!(
            md,
            "| {name} | {description} | {:.2} | {:.2} | {:.4} | {} | {:.0} | {} | {} | {} | {} | {:.1} |",
            m.damaged_fraction.unwrap_or(0.0) * 100.0,
            m.cracked_fraction.unwrap_or(0.0) * 100.0,
            m.dissipated_energy_j_per_m.unwrap_or(0.0),
            m.crack_count.unwrap_or(0),
            m.crack_length_mm.unwrap_or(0.0),
            m.dominant_cracks.unwrap_or(0),
            o.steps,
            o.counts.mechanics_solves,
            o.counts.mechanics_iterations,
            o.timing.total.as_secs_f64()
        );
    }
    md
}
