//! Runs a preset: builds the scene, steps it to the end, and feeds the observers (recording,
//! summary, progress). Data flows one way: preset → scene → solver → observers.

use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::preset::Preset;
use crate::solver::{Simulation, StageCounts, StepMetrics};

/// Severity of a log line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    Info,
    Warn,
    Error,
}

/// Wall time per stage (SPEC §15 `timing`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    pub setup: Duration,
    pub diffusion: Duration,
    pub mechanics: Duration,
    pub failure: Duration,
    pub cracks: Duration,
    pub recording: Duration,
    pub total: Duration,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStatus {
    /// Reached the drying time.
    Completed,
    /// Stopped early (Ctrl-C, or a new edit in watch mode) at a step boundary.
    Interrupted,
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub status: RunStatus,
    pub steps: u64,
    pub sim_time_s: f64,
    pub timing: Timing,
    pub counts: StageCounts,
    pub warnings: Vec<String>,
    pub final_metrics: StepMetrics,
}

/// Something that watches a run: the recording, the summary, the progress bar.
pub trait Observer {
    /// The scene is built; nothing has been stepped.
    fn start(&mut self, preset: &Preset, sim: &Simulation) -> Result<()>;
    /// After every step (cheap observers only).
    fn step(&mut self, _sim: &Simulation) {}
    /// A recorded step: step 0, every `record.every` steps, and the last one.
    fn record(&mut self, sim: &Simulation, metrics: &StepMetrics) -> Result<()>;
    /// A log line (parameters, warnings, errors).
    fn log(&mut self, _level: LogLevel, _text: &str) {}
    /// The run is over; write and close what is open. Called on interruption too.
    fn finish(&mut self, sim: &Simulation, outcome: &RunOutcome) -> Result<()>;
}

/// Builds the scene of `preset` and runs it, stopping at the next step boundary once `stop()`
/// is true. Observer failures abort the run after the others are finished.
pub fn run(preset: &Preset, observers: &mut [Box<dyn Observer + '_>], stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    let started = Instant::now();
    let config = preset.to_config();
    let mut sim = Simulation::new(config).with_context(|| format!("cannot set up preset {}", preset.name))?;
    let every = preset.record_every();
    let mut recording = Duration::ZERO;

    let mut notify =
        |observers: &mut [Box<dyn Observer + '_>], f: &mut dyn FnMut(&mut dyn Observer) -> Result<()>| -> Result<()> {
            let t0 = Instant::now();
            let mut first_error = None;
            for o in observers.iter_mut() {
                if let Err(e) = f(o.as_mut()) {
                    first_error.get_or_insert(e);
                }
            }
            recording += t0.elapsed();
            first_error.map_or(Ok(()), Err)
        };

    notify(observers, &mut |o| o.start(preset, &sim))?;
    notify(observers, &mut |o| {
        o.log(LogLevel::Info, &format!("parameters of preset {}:\n{}", preset.name, preset.to_toml()));
        Ok(())
    })?;
    let m0 = sim.metrics();
    notify(observers, &mut |o| o.record(&sim, &m0))?;

    let mut warned = 0;
    let mut last_recorded = 0;
    let mut step_error = None;
    while !sim.is_finished() {
        if stop() {
            break;
        }
        if let Err(e) = sim.step() {
            step_error = Some(e);
            break;
        }
        for w in &sim.warnings()[warned..] {
            notify(observers, &mut |o| {
                o.log(LogLevel::Warn, w);
                Ok(())
            })?;
        }
        warned = sim.warnings().len();
        for o in observers.iter_mut() {
            o.step(&sim);
        }
        if sim.step_count() % every == 0 || sim.is_finished() {
            let m = sim.metrics();
            notify(observers, &mut |o| o.record(&sim, &m))?;
            last_recorded = sim.step_count();
        }
    }
    let status = if sim.is_finished() && step_error.is_none() { RunStatus::Completed } else { RunStatus::Interrupted };
    if status == RunStatus::Interrupted && last_recorded != sim.step_count() {
        let m = sim.metrics();
        notify(observers, &mut |o| o.record(&sim, &m))?;
    }
    if let Some(e) = &step_error {
        let text = format!("run stopped at step {}: {e}", sim.step_count());
        notify(observers, &mut |o| {
            o.log(LogLevel::Error, &text);
            Ok(())
        })?;
    } else if status == RunStatus::Interrupted {
        let text = format!("run interrupted at step {} (t = {:.3} days)", sim.step_count(), sim.time_s() / 86_400.0);
        notify(observers, &mut |o| {
            o.log(LogLevel::Warn, &text);
            Ok(())
        })?;
    }

    let st = sim.timings();
    let mut outcome = RunOutcome {
        status,
        steps: sim.step_count(),
        sim_time_s: sim.time_s(),
        timing: Timing {
            setup: st.setup,
            diffusion: st.diffusion,
            mechanics: st.mechanics,
            failure: st.failure,
            cracks: st.cracks,
            recording,
            total: Duration::ZERO,
        },
        counts: sim.counts(),
        warnings: sim.warnings().to_vec(),
        final_metrics: sim.metrics(),
    };
    outcome.timing.total = started.elapsed();
    let finish_started = Instant::now();
    let mut first_error = None;
    for o in observers.iter_mut() {
        if let Err(e) = o.finish(&sim, &outcome) {
            first_error.get_or_insert(e);
        }
    }
    outcome.timing.recording += finish_started.elapsed();
    outcome.timing.total = started.elapsed();
    if let Some(e) = step_error {
        return Err(e).context(format!("preset {} failed", preset.name));
    }
    first_error.map_or(Ok(outcome), Err)
}
