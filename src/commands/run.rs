//! The run loop: builds the scene of a preset, steps it to the end, and feeds the observers.
//! Data flows one way: preset → scene → solver → observers.

use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::config::{self, Preset};
use crate::outputs::{LogLevel, Observer, RunOutcome, RunStatus, Timing};
use crate::solver::units::SECONDS_PER_DAY;
use crate::solver::Simulation;

/// The observers of one preset within a run.
pub struct Audience<'a, 'o> {
    pub preset: &'a Preset,
    pub observers: &'a mut [Box<dyn Observer + 'o>],
}

/// Whether two presets describe the same run: the same scene in SI units and the same record
/// cadence (their names and descriptions may differ: the seed's four families share the
/// baseline, A3 = B2 = C2 = D2).
pub fn same_run(a: &Preset, b: &Preset) -> bool {
    a.record_every() == b.record_every() && a.to_config() == b.to_config()
}

/// Builds the scene of `preset` and runs it, stopping at the next step boundary once `stop()`
/// is true. Observer failures abort the run after the others are finished.
pub fn run(preset: &Preset, observers: &mut [Box<dyn Observer + '_>], stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    run_shared(&mut [Audience { preset, observers }], stop)
}

/// Runs one scene for several presets that describe the same run ([`same_run`]), each
/// preset's observers seeing it under that preset's name and description: the run is
/// deterministic, so one simulation gives every one of them what its own would.
pub fn run_shared(audiences: &mut [Audience], stop: &dyn Fn() -> bool) -> Result<RunOutcome> {
    let started = Instant::now();
    let Some(lead) = audiences.first().map(|a| a.preset) else { anyhow::bail!("a run needs a preset") };
    if let Some(other) = audiences.iter().find(|a| !same_run(a.preset, lead)) {
        anyhow::bail!("presets {} and {} describe different runs; they cannot share one", lead.name, other.preset.name);
    }
    let config = lead.to_config();
    let mut sim = Simulation::new(config)
        .map_err(|e| anyhow::anyhow!("{}", config::explain_setup_error(&e)))
        .with_context(|| format!("cannot set up preset {}", lead.name))?;
    let every = lead.record_every();
    let mut recording = Duration::ZERO;

    let mut notify =
        |audiences: &mut [Audience], f: &mut dyn FnMut(&Preset, &mut dyn Observer) -> Result<()>| -> Result<()> {
            let t0 = Instant::now();
            let mut first_error = None;
            for a in audiences.iter_mut() {
                for o in a.observers.iter_mut() {
                    if let Err(e) = f(a.preset, o.as_mut()) {
                        first_error.get_or_insert(e);
                    }
                }
            }
            recording += t0.elapsed();
            first_error.map_or(Ok(()), Err)
        };

    notify(audiences, &mut |preset, o| o.start(preset, &sim))?;
    notify(audiences, &mut |preset, o| {
        o.log(LogLevel::Info, &format!("parameters of preset {}:\n{}", preset.name, preset.to_toml()));
        Ok(())
    })?;
    let m0 = sim.metrics();
    notify(audiences, &mut |_, o| o.record(&sim, &m0))?;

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
            notify(audiences, &mut |_, o| {
                o.log(LogLevel::Warn, w);
                Ok(())
            })?;
        }
        warned = sim.warnings().len();
        for o in audiences.iter_mut().flat_map(|a| a.observers.iter_mut()) {
            o.step(&sim);
        }
        if sim.step_count() % every == 0 || sim.is_finished() {
            let m = sim.metrics();
            notify(audiences, &mut |_, o| o.record(&sim, &m))?;
            last_recorded = sim.step_count();
        }
    }
    let status = if sim.is_finished() && step_error.is_none() { RunStatus::Completed } else { RunStatus::Interrupted };
    if status == RunStatus::Interrupted && last_recorded != sim.step_count() {
        let m = sim.metrics();
        notify(audiences, &mut |_, o| o.record(&sim, &m))?;
    }
    if let Some(e) = &step_error {
        let text = format!("run stopped at step {}: {e}", sim.step_count());
        notify(audiences, &mut |_, o| {
            o.log(LogLevel::Error, &text);
            Ok(())
        })?;
    } else if status == RunStatus::Interrupted {
        let text =
            format!("run interrupted at step {} (t = {:.3} days)", sim.step_count(), sim.time_s() / SECONDS_PER_DAY);
        notify(audiences, &mut |_, o| {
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
    for o in audiences.iter_mut().flat_map(|a| a.observers.iter_mut()) {
        if let Err(e) = o.finish(&sim, &outcome) {
            first_error.get_or_insert(e);
        }
    }
    outcome.timing.recording += finish_started.elapsed();
    outcome.timing.total = started.elapsed();
    if let Some(e) = step_error {
        return Err(e).context(format!("preset {} failed", lead.name));
    }
    first_error.map_or(Ok(outcome), Err)
}
