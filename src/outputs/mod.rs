//! The outputs of a run: everything that watches one implements [`Observer`] — the Rerun
//! recording ([`recording`]), the JSON summary ([`summary`]), CSV and VTK exports
//! ([`export`]), the PNG picture ([`picture`]) and the progress bar ([`progress`]). Files are
//! written whole or not at all ([`atomic`]).
//!
//! A new output is one more `Observer`: it implements the methods it needs (the others do
//! nothing) and `commands::execute` adds it when its flag is given.

pub mod atomic;
pub mod blueprint;
pub mod export;
pub mod picture;
pub mod progress;
pub mod recording;
pub mod snapshots;
pub mod summary;

use std::time::Duration;

use anyhow::Result;

use crate::config::Preset;
use crate::solver::units::MPA_PER_PA;
use crate::solver::{Simulation, StageCounts, StepMetrics};

/// The intact strength of each real particle in MPa as the recording and the exports write it:
/// NaN where a particle never fails (docs/model.md §7.7, §14). With `cracking`.
pub fn intact_strength_mpa(sim: &Simulation) -> Option<Vec<f64>> {
    let strength = sim.intact_strength_pa()?;
    Some(strength.iter().map(|s| s.map_or(f64::NAN, |v| v * MPA_PER_PA)).collect())
}

/// Severity of a log line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    Info,
    Warn,
    Error,
}

/// Wall time per stage (docs/model.md §15 `timing`).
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

impl RunStatus {
    /// The word the outputs use: `completed` or `interrupted`.
    pub fn word(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Interrupted => "interrupted",
        }
    }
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

/// Something that watches a run. Every method has a default that does nothing, so an output
/// implements only what it uses.
pub trait Observer {
    /// The scene is built; nothing has been stepped.
    fn start(&mut self, _preset: &Preset, _sim: &Simulation) -> Result<()> {
        Ok(())
    }
    /// After every step (cheap observers only).
    fn step(&mut self, _sim: &Simulation) {}
    /// A recorded step: step 0, every `record.every` steps, and the last one.
    fn record(&mut self, _sim: &Simulation, _metrics: &StepMetrics) -> Result<()> {
        Ok(())
    }
    /// A log line (parameters, warnings, errors).
    fn log(&mut self, _level: LogLevel, _text: &str) {}
    /// The run is over; write and close what is open. Called on interruption too.
    fn finish(&mut self, _sim: &Simulation, _outcome: &RunOutcome) -> Result<()> {
        Ok(())
    }
}
