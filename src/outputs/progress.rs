//! A progress bar on stderr (simulated days and ETA), shown only on a terminal.

use std::io::IsTerminal;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};

use super::{Observer, RunOutcome};
use crate::config::Preset;
use crate::solver::units::SECONDS_PER_DAY;
use crate::solver::Simulation;

/// The progress bar of one run.
pub struct ProgressObserver {
    bar: Option<ProgressBar>,
}

impl ProgressObserver {
    /// A bar when stderr is a terminal and `quiet` is off.
    pub fn new(quiet: bool) -> Self {
        let enabled = !quiet && std::io::stderr().is_terminal();
        ProgressObserver { bar: enabled.then(ProgressBar::hidden) }
    }
}

impl Observer for ProgressObserver {
    fn start(&mut self, preset: &Preset, sim: &Simulation) -> Result<()> {
        if self.bar.is_some() {
            let days = sim.config().t_end_s / SECONDS_PER_DAY;
            let bar = ProgressBar::new((days * 1000.0).round() as u64);
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {msg} elapsed {elapsed_precise} eta {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.set_prefix(preset.name.clone());
            self.bar = Some(bar);
        }
        Ok(())
    }

    fn step(&mut self, sim: &Simulation) {
        if let Some(bar) = &self.bar {
            let days = sim.time_s() / SECONDS_PER_DAY;
            bar.set_position((days * 1000.0).round() as u64);
            bar.set_message(format!(
                "day {days:.2}/{:.1} step {}",
                sim.config().t_end_s / SECONDS_PER_DAY,
                sim.step_count()
            ));
        }
    }

    fn finish(&mut self, _sim: &Simulation, _outcome: &RunOutcome) -> Result<()> {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        Ok(())
    }
}
