//! The run loop: builds the scene of a preset, steps it to the end, and feeds the observers.
//! Data flows one way: preset → scene → solver → observers.

use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::config::{self, Preset};
use crate::outputs::{LogLevel, Observer, RunOutcome, RunStatus, Timing};
use crate::solver::units::SECONDS_PER_DAY;
use crate::solver::Simulation;

/// Builds the scene of `preset` and runs it, stopping at the next step boundary once `stop()`
/// is true. Observer failures abort the run after the others are finished.
pub fn run(preset: &Preset, observers: &mut [Box<dyn Observer + '_>], stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    let started = Instant::now();
    let config = preset.to_config();
    let mut sim = Simulation::new(config)
        .map_err(|e| anyhow::anyhow!("{}", config::explain_setup_error(&e)))
        .with_context(|| format!("cannot set up preset {}", preset.name))?;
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
        let text =
            format!("run interrupted at step {} (t = {:.3} days)", sim.step_count(), sim.time_s() / SECONDS_PER_DAY);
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
