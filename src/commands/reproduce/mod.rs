//! `workbench reproduce`: the 16 schemes of the seed's Table 2, each over several random
//! structures (seeds), under one or more modelling choices ([`Physics`]); every run's metrics in
//! a CSV, the trends with their uncertainty and the seed's statements checked one by one in a
//! report, and the seed's figures remade (docs/model.md §16).
//!
//! Runs are kept: each writes its recording, summary and figure tiles under
//! `DIR/<physics>/<scheme>-seed<k>.*`, and a stopped `reproduce` started again with the same
//! settings re-runs only what did not finish. The report is built from the files, never from
//! memory, so a resumed study reports exactly what an unbroken one does.

pub mod figures;
pub mod records;
pub mod report;
pub mod statistics;
pub mod verdicts;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use toml::Value;

use super::batch::{group_names, run_batch, same_run_groups, Spread};
use super::execute::{self, Outputs};
use super::run_all::schemes;
use crate::config::{self, Preset};
use crate::outputs::atomic::{partial_path, write_atomically};
use crate::outputs::recording::SinkSpec;
use crate::outputs::snapshots::{with_suffix, SnapshotSpec};
use crate::outputs::RunStatus;
use records::RunRecord;

/// Days at which the humidity field is kept for the figures (the seed's Figures 3–6 show the
/// drying in stages; it does not give their days, these are ours).
pub const FIGURE_DAYS: [f64; 4] = [1.0, 7.0, 14.0, 28.0];
/// Side of one figure tile (px).
pub const TILE_PX: usize = 240;
/// Random structures per scheme unless `--seeds` says otherwise.
pub const DEFAULT_SEEDS: u32 = 5;
/// `--quick`: the particle spacing (mm), the seeds, and the schemes: one per family, and C4
/// beside C1 so that the C family's humidity can be compared across α.
pub const QUICK_DX_MM: f64 = 2.0;
pub const QUICK_SEEDS: u32 = 2;
pub const QUICK_SCHEMES: [&str; 5] = ["A1", "B1", "C1", "C4", "D1"];
/// The surface exchange factor of the `exchange` physics (m/s): the value assumed typical in
/// docs/model.md §4.1 (`presets/sea-air.toml`).
pub const EXCHANGE_FACTOR_M_PER_S: f64 = 1e-8;
/// Steps between the recordings' sends unless `--every` says otherwise: a study's recordings
/// are many (80 at the defaults, about 100 MB each when every step is sent at dx = 0.5 mm); the
/// first and last steps are always sent, and no number of the report depends on it.
pub const DEFAULT_RECORD_EVERY: u64 = 10;

/// A modelling choice the study is run under, so that a reader sees which of the seed's
/// conclusions depend on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Physics {
    /// The presets as they are: the crack band, the held surface.
    Defaults,
    /// The seed's strength law (`cracks.model = "strength"`).
    Strength,
    /// Surface moisture exchange instead of the held surface
    /// (`drying.surface_factor_m_per_s = 1e-8`).
    Exchange,
}

impl Physics {
    pub const ALL: [Physics; 3] = [Physics::Defaults, Physics::Strength, Physics::Exchange];

    pub fn name(self) -> &'static str {
        match self {
            Physics::Defaults => "defaults",
            Physics::Strength => "strength",
            Physics::Exchange => "exchange",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Physics::Defaults => "the defaults (crack band, held surface)",
            Physics::Strength => "the seed's strength law (cracks.model = \"strength\")",
            Physics::Exchange => "surface exchange, f = 1e-8 m/s, instead of the held surface",
        }
    }

    pub fn parse(word: &str) -> Result<Physics> {
        Physics::ALL.into_iter().find(|p| p.name() == word).with_context(|| {
            let names: Vec<_> = Physics::ALL.iter().map(|p| p.name()).collect();
            format!("--physics {word}: not one of {}", names.join(", "))
        })
    }

    /// The preset keys this choice sets.
    pub fn overrides(self) -> Vec<(String, Value)> {
        match self {
            Physics::Defaults => Vec::new(),
            Physics::Strength => vec![("cracks.model".into(), Value::String("strength".into()))],
            Physics::Exchange => {
                vec![("drying.surface_factor_m_per_s".into(), Value::Float(EXCHANGE_FACTOR_M_PER_S))]
            }
        }
    }
}

/// What `reproduce` runs and where.
#[derive(Clone, Debug)]
pub struct ReproduceRequest {
    pub presets_dir: PathBuf,
    pub out_dir: PathBuf,
    /// Random structures per scheme (seeds 1..=N); `None`: 5, or 2 with `quick`.
    pub seeds: Option<u32>,
    pub jobs: Option<usize>,
    /// `record.every` of the runs' recordings (default `DEFAULT_RECORD_EVERY`).
    pub every: Option<u64>,
    /// dx = 2 mm, 2 seeds, [`QUICK_SCHEMES`].
    pub quick: bool,
    /// Only these schemes (default: all 16, or the quick ones).
    pub only: Vec<String>,
    pub physics: Vec<Physics>,
    /// `--set` values for every run (after the physics' own).
    pub sets: Vec<String>,
    /// Start over: re-run every run even if its files are complete.
    pub force: bool,
    pub quiet: bool,
}

/// What a study runs, kept as `DIR/reproduce.json`. A study started again in the same folder
/// keeps every finished run of its plan; it may name more (or fewer) schemes, seeds or physics,
/// but not other `--set` values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub schemes: Vec<String>,
    pub seeds: Vec<u64>,
    pub physics: Vec<Physics>,
    /// Every run's `--set` values beyond the physics' (the quick spacing first).
    pub sets: Vec<String>,
    /// `record.every` of the recordings (not a model setting: a resumed study may change it).
    #[serde(default = "default_every")]
    pub record_every: u64,
}

fn default_every() -> u64 {
    DEFAULT_RECORD_EVERY
}

/// One run of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct RunId {
    pub physics: Physics,
    pub scheme: String,
    pub seed: u64,
}

impl RunId {
    /// `DIR/<physics>/<scheme>-seed<k>`, to which each output adds its extension.
    pub fn prefix(&self, out_dir: &Path) -> PathBuf {
        out_dir.join(self.physics.name()).join(format!("{}-seed{}", self.scheme, self.seed))
    }
    fn file(&self, out_dir: &Path, ext: &str) -> PathBuf {
        with_suffix(&self.prefix(out_dir), ext)
    }
    pub fn summary(&self, out_dir: &Path) -> PathBuf {
        self.file(out_dir, "json")
    }
    pub fn recording(&self, out_dir: &Path) -> PathBuf {
        self.file(out_dir, "rrd")
    }
    pub fn snapshots(&self, out_dir: &Path) -> SnapshotSpec {
        SnapshotSpec { prefix: self.prefix(out_dir), days: FIGURE_DAYS.to_vec(), tile_px: TILE_PX }
    }
}

impl Plan {
    /// The runs' `--set` values as the report and the figures name them; `None` for the
    /// presets' own settings.
    pub fn settings(&self) -> Option<String> {
        (!self.sets.is_empty()).then(|| self.sets.join(", "))
    }

    pub fn of(request: &ReproduceRequest) -> Result<Plan> {
        let schemes: Vec<String> = if !request.only.is_empty() {
            request.only.clone()
        } else if request.quick {
            QUICK_SCHEMES.iter().map(|s| s.to_string()).collect()
        } else {
            schemes()
        };
        let n = request.seeds.unwrap_or(if request.quick { QUICK_SEEDS } else { DEFAULT_SEEDS });
        if n == 0 {
            anyhow::bail!("--seeds 0: at least 1 random structure per scheme (2 or more for intervals)");
        }
        if request.physics.is_empty() {
            anyhow::bail!("--physics: name at least one of defaults, strength, exchange");
        }
        let mut physics = request.physics.clone();
        physics.sort();
        physics.dedup();
        let mut sets = Vec::new();
        if request.quick {
            sets.push(format!("geometry.dx_mm={QUICK_DX_MM}"));
        }
        sets.extend(request.sets.iter().cloned());
        let record_every = request.every.unwrap_or(DEFAULT_RECORD_EVERY);
        if record_every == 0 {
            anyhow::bail!("--every 0: send at least every step (1) or fewer");
        }
        Ok(Plan { schemes, seeds: (1..=u64::from(n)).collect(), physics, sets, record_every })
    }

    /// Every run: by physics, then by seed, then by scheme, so that a study stopped part way
    /// has every scheme at its first seeds.
    pub fn runs(&self) -> Vec<RunId> {
        let mut runs = Vec::new();
        for &physics in &self.physics {
            for &seed in &self.seeds {
                for scheme in &self.schemes {
                    runs.push(RunId { physics, scheme: scheme.clone(), seed });
                }
            }
        }
        runs
    }

    /// The preset of one run: the scheme, the physics' keys, the plan's sets, the seed.
    pub fn preset(&self, presets_dir: &Path, run: &RunId) -> Result<Preset> {
        let mut overrides = run.physics.overrides();
        for s in &self.sets {
            overrides.push(config::parse_set(s)?);
        }
        overrides.push(("seed".into(), Value::Integer(run.seed as i64)));
        overrides.extend(execute::every_override(Some(self.record_every)));
        let path = config::locate(&run.scheme, presets_dir)?;
        let mut preset = Preset::load(&path, &overrides)
            .with_context(|| format!("{} under {} (seed {})", run.scheme, run.physics.name(), run.seed))?;
        preset.name = format!("{}-seed{}-{}", run.scheme, run.seed, run.physics.name());
        Ok(preset)
    }
}

/// Whether a run's files are complete: its summary says it reached the end, and the figure
/// tiles and field measures are there.
pub fn finished(run: &RunId, out_dir: &Path) -> bool {
    let summary = run.summary(out_dir);
    let completed = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|doc| doc["status"] == RunStatus::Completed.word());
    let spec = run.snapshots(out_dir);
    completed && spec.fields_json().is_file() && spec.cracks_png().is_file() && spec.humidity_png().is_file()
}

/// What a `reproduce` did.
#[derive(Clone, Debug)]
pub struct ReproduceResult {
    pub plan: Plan,
    /// Every finished run's record, in plan order.
    pub records: Vec<RunRecord>,
    /// Runs made now, and runs kept from before.
    pub ran: usize,
    pub kept: usize,
    /// Simulations made now: fewer than `ran` where runs shared one (the same scene under two
    /// scheme names, as the baseline is in every family).
    pub simulated: usize,
    /// Runs of the plan not finished (interrupted).
    pub missing: usize,
    pub wall_s: f64,
    /// Processor time of this process over the study (user + system, s), where the system
    /// reports it.
    pub cpu_s: Option<f64>,
    pub spread: Spread,
    pub report: PathBuf,
}

const PLAN_FILE: &str = "reproduce.json";
/// Held while a study runs in a folder: its process id.
pub const LOCK_FILE: &str = "reproduce.lock";
pub const CSV_FILE: &str = "runs.csv";
pub const REPORT_FILE: &str = "report.md";
pub const TIMING_FILE: &str = "timing.json";

/// Runs what the plan still lacks, then writes `runs.csv`, `report.md` and the figures from
/// every finished run's files, and appends this invocation's cost to `timing.json`. Stops
/// starting runs once `stop()` is true (the runs in progress end at their next step and are
/// re-run on resume).
pub fn reproduce(request: &ReproduceRequest, stop: &(dyn Fn() -> bool + Sync)) -> Result<ReproduceResult> {
    let plan = Plan::of(request)?;
    let out = &request.out_dir;
    std::fs::create_dir_all(out).with_context(|| format!("--out {}: cannot create the directory", out.display()))?;
    let _lock = StudyLock::take(out)?;
    let plan_path = out.join(PLAN_FILE);
    if let Ok(text) = std::fs::read_to_string(&plan_path) {
        let earlier: Plan = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a reproduce plan; choose another --out", plan_path.display()))?;
        // The kept runs are reused by name (physics, scheme, seed): other schemes, seeds or
        // physics only add runs; other --set values would mix two models under one name.
        if earlier.sets != plan.sets && !request.force {
            anyhow::bail!(
                "{} holds runs made with other settings ({:?}, now {:?}); pass --force to re-run them there or \
                 choose another --out",
                out.display(),
                earlier.sets,
                plan.sets
            );
        }
    }
    write_atomically(&plan_path, serde_json::to_string_pretty(&plan)?.as_bytes())?;
    let runs = plan.runs();
    // Load every preset first, so a bad one stops the study before hours of work.
    let presets: Vec<Preset> = runs.iter().map(|r| plan.preset(&request.presets_dir, r)).collect::<Result<_>>()?;
    for physics in &plan.physics {
        std::fs::create_dir_all(out.join(physics.name()))?;
    }
    let todo: Vec<usize> = (0..runs.len()).filter(|&k| request.force || !finished(&runs[k], out)).collect();
    let kept = runs.len() - todo.len();
    // What a crashed run left (the study holds the folder, so no other run is writing them).
    for &k in &todo {
        let spec = runs[k].snapshots(out);
        for file in
            [runs[k].recording(out), runs[k].summary(out), spec.humidity_png(), spec.cracks_png(), spec.fields_json()]
        {
            let _ = std::fs::remove_file(partial_path(&file));
        }
    }
    // Runs that describe the same run (a seed's baseline under its four family names) are
    // simulated once, each writing its own files.
    let pending: Vec<&Preset> = todo.iter().map(|&k| &presets[k]).collect();
    let groups = same_run_groups(&pending);
    if !request.quiet {
        eprintln!(
            "reproduce: {} runs ({} schemes × {} seeds × {} physics); {} to run as {} simulations, {kept} kept from before",
            runs.len(),
            plan.schemes.len(),
            plan.seeds.len(),
            plan.physics.len(),
            todo.len(),
            groups.len()
        );
    }
    let started = Instant::now();
    let cpu_before = process_cpu_s();
    let done = AtomicUsize::new(0);
    let (outcomes, spread) = run_batch(
        groups.len(),
        request.jobs,
        stop,
        &|g| {
            let outputs: Vec<Outputs> = groups[g]
                .iter()
                .map(|&j| {
                    let run = &runs[todo[j]];
                    Outputs {
                        sinks: SinkSpec { save: Some(run.recording(out)), force: true, ..Default::default() },
                        summary: Some(run.summary(out)),
                        snapshots: Some(run.snapshots(out)),
                        // A run not finished is re-run over whatever it left.
                        force: true,
                        quiet: true,
                        ..Default::default()
                    }
                })
                .collect();
            let members: Vec<(&Preset, &Outputs)> = groups[g].iter().map(|&j| pending[j]).zip(&outputs).collect();
            execute::execute_shared(&members, stop).with_context(|| group_names(&pending, &groups[g]))
        },
        &|g, outcome| {
            if !request.quiet {
                let m = &outcome.final_metrics;
                for &j in &groups[g] {
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    eprintln!(
                        "[{n:>3}/{}] {:<22} {:>6.1} s  damaged {:>5.2} %  {:>6.0} mm skeleton  {:>2} dominant{}",
                        todo.len(),
                        pending[j].name,
                        outcome.timing.total.as_secs_f64(),
                        m.damaged_fraction.or(m.failed_fraction).unwrap_or(0.0) * 100.0,
                        m.crack_length_mm.unwrap_or(0.0),
                        m.dominant_cracks.unwrap_or(0),
                        if outcome.status == RunStatus::Interrupted { "  (interrupted)" } else { "" }
                    );
                }
            }
        },
    )?;
    let ran = groups
        .iter()
        .zip(&outcomes)
        .filter(|(_, o)| o.as_ref().is_some_and(|o| o.status == RunStatus::Completed))
        .map(|(g, _)| g.len())
        .sum::<usize>();
    let simulated = outcomes.iter().flatten().filter(|o| o.status == RunStatus::Completed).count();
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = process_cpu_s().zip(cpu_before).map(|(a, b)| a - b);
    let mut records = Vec::new();
    for run in runs.iter().filter(|r| finished(r, out)) {
        records.push(RunRecord::read(run, out)?);
    }
    let missing = runs.len() - records.len();
    write_atomically(&out.join(CSV_FILE), records::csv(&records).as_bytes())?;
    let study = report::Study::of(&plan, &records);
    let report_path = out.join(REPORT_FILE);
    write_atomically(&report_path, report::markdown(&study, missing).as_bytes())?;
    figures::write_all(&plan, &study, out)?;
    // One entry per invocation, appended: a resumed study keeps the cost of its earlier parts.
    let timing_path = out.join(TIMING_FILE);
    let mut sessions: Vec<serde_json::Value> =
        std::fs::read_to_string(&timing_path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default();
    sessions.push(serde_json::json!({
        "runs_made": ran,
        // Fewer where runs shared one simulation (the baseline under its family names).
        "simulations": simulated,
        "runs_kept": kept,
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "jobs": spread.jobs,
        "threads": spread.threads,
        "steps": outcomes.iter().flatten().map(|o| o.steps).sum::<u64>(),
    }));
    write_atomically(&timing_path, serde_json::to_string_pretty(&sessions)?.as_bytes())?;
    if !request.quiet {
        eprintln!(
            "reproduce: {ran} runs made ({simulated} simulations) in {wall_s:.0} s{} ({} at a time on {} threads), {kept} kept; {} of {} finished; report {}",
            cpu_s.map_or(String::new(), |c| format!(", {c:.0} core-seconds")),
            spread.jobs,
            spread.threads,
            records.len(),
            runs.len(),
            report_path.display()
        );
        if missing > 0 {
            eprintln!("reproduce: {missing} runs not finished; run the same command again to finish them");
        }
    }
    Ok(ReproduceResult { plan, records, ran, kept, simulated, missing, wall_s, cpu_s, spread, report: report_path })
}

/// One study at a time in a folder: `DIR/reproduce.lock` holds the process id of the study
/// running there, and is taken over only when that process is gone (a crash).
struct StudyLock {
    path: PathBuf,
}

impl StudyLock {
    fn take(out_dir: &Path) -> Result<StudyLock> {
        let path = out_dir.join(LOCK_FILE);
        let me = std::process::id();
        if let Some(pid) = std::fs::read_to_string(&path).ok().and_then(|t| t.trim().parse::<u32>().ok()) {
            // Where /proc is missing the holder cannot be checked, and the lock is respected.
            let alive = pid != me && (!Path::new("/proc").is_dir() || Path::new(&format!("/proc/{pid}")).exists());
            if alive {
                anyhow::bail!(
                    "{}: another reproduce (process {pid}) is running in {}; wait for it, or remove the file if it is not",
                    path.display(),
                    out_dir.display()
                );
            }
        }
        write_atomically(&path, me.to_string().as_bytes())?;
        Ok(StudyLock { path })
    }
}

impl Drop for StudyLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// User + system processor time of this process (s), from /proc on Linux; `None` elsewhere.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces, inside parentheses).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // The kernel's clock ticks are 100 per second on every Linux configuration that matters here
    // (USER_HZ is fixed at 100 for the /proc interface).
    Some(ticks / 100.0)
}
