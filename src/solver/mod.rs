//! The solver core: a 2D SPH model of a drying concrete disk.
//!
//! Physics lives in small modules named for it (geometry, meso-structure, kernel, neighbours,
//! diffusion, …) behind one [`Simulation`] type. The core knows nothing of presets, recordings,
//! viewers, file watching or the command line: those layers read from it, never the reverse.

pub mod diffusion;
pub mod exact;
pub mod geometry;
pub mod kernel;
pub mod linalg;
pub mod materials;
pub mod meso;
pub mod neighbours;

use std::time::{Duration, Instant};

use diffusion::{Diffusion, DiffusionError, DiffusionOptions, DiffusionStepReport};
use geometry::ParticleSet;
use kernel::{Kernel, KernelKind};
use materials::Materials;
use meso::{MesoConfig, MesoError, MesoStructure, Phase};
use neighbours::NeighbourList;

/// Which physics a scene computes (SPEC §8). Only named effects are built and stepped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Effects {
    pub diffusion: bool,
    pub shrinkage: bool,
    pub cracking: bool,
}

impl Effects {
    pub const DIFFUSION_ONLY: Effects = Effects { diffusion: true, shrinkage: false, cracking: false };

    /// The names, in the order of SPEC §8.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.diffusion {
            v.push("diffusion");
        }
        if self.shrinkage {
            v.push("shrinkage");
        }
        if self.cracking {
            v.push("cracking");
        }
        v
    }
}

/// How time advances. The implicit integrators take a geometric ramp of steps, small at first
/// where the surface humidity jumps, growing to `dt_max_s`; the explicit one a fixed step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepping {
    /// A fixed step (s) instead of the ramp; for the explicit integrator it must not exceed
    /// the stability bound.
    pub fixed_dt_s: Option<f64>,
    pub dt_initial_s: f64,
    pub dt_growth: f64,
    pub dt_max_s: f64,
}

/// Fraction of the stability bound the explicit integrator uses when no fixed step is given.
pub const EXPLICIT_SAFETY: f64 = 0.9;

/// Everything a simulation needs, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationConfig {
    pub effects: Effects,
    /// Disk radius R (m).
    pub radius_m: f64,
    /// Lattice spacing (m).
    pub dx_m: f64,
    /// Smoothing length over spacing.
    pub h_over_dx: f64,
    pub kernel: KernelKind,
    pub meso: MesoConfig,
    pub materials: Materials,
    /// Initial relative humidity h0.
    pub h0: f64,
    /// Boundary relative humidity h_b.
    pub h_boundary: f64,
    /// Drying time (s).
    pub t_end_s: f64,
    /// Mortar humidity diffusivity Dh (m²/s).
    pub dh_m2_per_s: f64,
    /// Shrinkage coefficient α (per unit relative humidity).
    pub alpha: f64,
    pub diffusion: DiffusionOptions,
    pub time: TimeStepping,
}

/// Setup failures.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error(transparent)]
    Meso(#[from] MesoError),
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
    #[error("{0}")]
    Invalid(String),
}

/// Failures while stepping.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
}

/// Wall time spent per stage of the solver (SPEC §15 `timing`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    pub setup: Duration,
    pub diffusion: Duration,
    pub mechanics: Duration,
    pub failure: Duration,
    pub cracks: Duration,
}

/// Work counts per stage, so a report shows which stages ran (SPEC §8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageCounts {
    pub diffusion_steps: u64,
    pub cg_iterations: u64,
    pub mechanics_solves: u64,
    pub mechanics_iterations: u64,
    pub failure_checks: u64,
    pub crack_analyses: u64,
}

/// The scalar state of the scene at one step (SPEC §7 metrics, §15 `steps`). Metrics of
/// effects a scene does not compute are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepMetrics {
    pub step: u64,
    pub sim_time_s: f64,
    pub mean_humidity: f64,
    /// Total moisture Σ h V over the real particles per unit thickness (m²).
    pub total_moisture_m2: f64,
    pub min_humidity: f64,
    pub max_humidity: f64,
    pub failed_fraction: Option<f64>,
    pub crack_count: Option<usize>,
    pub crack_length_mm: Option<f64>,
    pub dominant_cracks: Option<usize>,
    pub max_principal_stress_mpa: Option<f64>,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Index of the step just taken (1 for the first).
    pub step: u64,
    /// Simulated time after the step (s).
    pub time_s: f64,
    pub diffusion: Option<DiffusionStepReport>,
}

/// A drying concrete disk: particles, meso-structure, fields and the stages that step them.
pub struct Simulation {
    config: SimulationConfig,
    particles: ParticleSet,
    kernel: Kernel,
    neighbours: NeighbourList,
    meso: MesoStructure,
    phases: Vec<Phase>,
    /// Relative humidity of every particle, boundary ones included.
    humidity: Vec<f64>,
    diffusion: Option<Diffusion>,
    time_s: f64,
    step: u64,
    nominal_dt: f64,
    timings: StageTimings,
    counts: StageCounts,
    warnings: Vec<String>,
}

impl Simulation {
    /// Builds the scene: lattice, meso-structure, phases, neighbour lists and the operators of
    /// the named effects.
    pub fn new(config: SimulationConfig) -> Result<Self, SetupError> {
        let started = Instant::now();
        if !(config.radius_m > 0.0 && config.dx_m > 0.0 && config.dx_m < config.radius_m) {
            return Err(SetupError::Invalid(format!(
                "geometry: need 0 < dx < R, got dx = {} m, R = {} m",
                config.dx_m, config.radius_m
            )));
        }
        let kernel = Kernel::new(config.kernel, config.h_over_dx * config.dx_m);
        let ring = if config.effects.diffusion {
            config.diffusion.boundary.ring_thickness(config.diffusion.operator, kernel.support())
        } else {
            0.0
        };
        let particles = ParticleSet::lattice_disk(config.radius_m, config.dx_m, ring);
        let meso = meso::generate(&config.meso, config.radius_m)?;
        let phases = meso::assign_phases(&particles, &meso, config.dx_m);
        let neighbours = NeighbourList::build(&particles.x, &particles.y, kernel.support());

        let mut humidity = vec![config.h0; particles.len()];
        let diffusion = if config.effects.diffusion {
            let diffusivity: Vec<f64> =
                phases.iter().map(|&p| config.dh_m2_per_s * config.materials.of(p).diffusivity_ratio).collect();
            let mut d =
                Diffusion::new(&particles, &neighbours, &kernel, &diffusivity, config.h_boundary, config.diffusion)?;
            for &g in d.held() {
                humidity[g as usize] = config.h_boundary;
            }
            if !config.diffusion.integrator.is_implicit() {
                if let Some(dt) = config.time.fixed_dt_s {
                    d.check_explicit_step(dt)?;
                }
            }
            Some(d)
        } else {
            None
        };

        let mut diffusion = diffusion;
        let nominal_dt = match (config.time.fixed_dt_s, diffusion.as_mut()) {
            (Some(dt), _) => dt,
            (None, Some(d)) if !d.options().integrator.is_implicit() => EXPLICIT_SAFETY * d.explicit_bound(),
            _ => config.time.dt_initial_s,
        };

        let mut sim = Simulation {
            config,
            particles,
            kernel,
            neighbours,
            meso,
            phases,
            humidity,
            diffusion,
            time_s: 0.0,
            step: 0,
            nominal_dt,
            timings: StageTimings::default(),
            counts: StageCounts::default(),
            warnings: Vec::new(),
        };
        sim.timings.setup = started.elapsed();
        Ok(sim)
    }

    pub fn config(&self) -> &SimulationConfig {
        &self.config
    }
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }
    pub fn meso(&self) -> &MesoStructure {
        &self.meso
    }
    /// Phase of each real particle.
    pub fn phases(&self) -> &[Phase] {
        &self.phases[..self.particles.n_real]
    }
    /// Relative humidity of each real particle.
    pub fn humidity(&self) -> &[f64] {
        &self.humidity[..self.particles.n_real]
    }
    /// Relative humidity of every particle, boundary ones after the real ones.
    pub fn humidity_all(&self) -> &[f64] {
        &self.humidity
    }
    /// Mean humidity over the real particles (all have the same volume).
    pub fn mean_humidity(&self) -> f64 {
        let h = self.humidity();
        h.iter().sum::<f64>() / h.len() as f64
    }
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    pub fn step_count(&self) -> u64 {
        self.step
    }
    pub fn timings(&self) -> StageTimings {
        self.timings
    }
    pub fn counts(&self) -> StageCounts {
        self.counts
    }
    /// Warnings raised so far (unconverged solves, …), in order.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
    pub fn is_finished(&self) -> bool {
        self.time_s >= self.config.t_end_s * (1.0 - 1e-12)
    }
    /// The explicit stability bound (s), if the diffusion stage exists.
    pub fn explicit_bound_s(&mut self) -> Option<f64> {
        self.diffusion.as_mut().map(|d| d.explicit_bound())
    }

    /// The metrics of the current state.
    pub fn metrics(&self) -> StepMetrics {
        let h = self.humidity();
        let (lo, hi) = h.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let sum: f64 = h.iter().sum();
        StepMetrics {
            step: self.step,
            sim_time_s: self.time_s,
            mean_humidity: sum / h.len() as f64,
            total_moisture_m2: sum * self.particles.volume(),
            min_humidity: lo,
            max_humidity: hi,
            failed_fraction: None,
            crack_count: None,
            crack_length_mm: None,
            dominant_cracks: None,
            max_principal_stress_mpa: None,
        }
    }

    /// Number of particles of each phase, in `Phase::ALL` order.
    pub fn phase_counts(&self) -> [usize; 3] {
        let mut c = [0; 3];
        for p in self.phases() {
            c[p.index()] += 1;
        }
        c
    }

    /// One step to at most `t_end`.
    pub fn step(&mut self) -> Result<Option<StepReport>, StepError> {
        if self.is_finished() {
            return Ok(None);
        }
        let t_end = self.config.t_end_s;
        self.step_towards(t_end).map(Some)
    }

    /// Steps until exactly `t` (s), trimming the last step; `t` is capped at the end time.
    pub fn advance_to(&mut self, t: f64) -> Result<(), StepError> {
        let t = t.min(self.config.t_end_s);
        while self.time_s < t * (1.0 - 1e-12) {
            self.step_towards(t)?;
        }
        Ok(())
    }

    fn step_towards(&mut self, target: f64) -> Result<StepReport, StepError> {
        let remaining = target - self.time_s;
        let mut dt = self.nominal_dt.min(remaining);
        // Do not leave a sliver of a step behind.
        if remaining - dt < 1e-9 * target.max(1.0) {
            dt = remaining;
        }
        let mut diffusion_report = None;
        if let Some(d) = self.diffusion.as_mut() {
            let t0 = Instant::now();
            let report = d.step(&mut self.humidity, dt)?;
            self.timings.diffusion += t0.elapsed();
            self.counts.diffusion_steps += 1;
            if let Some(cg) = report.cg {
                self.counts.cg_iterations += cg.iterations as u64;
                if !cg.converged {
                    self.warnings.push(format!(
                        "step {}: humidity solve stopped after {} CG iterations at residual {:.3e} (tolerance {:.1e})",
                        self.step + 1,
                        cg.iterations,
                        cg.residual,
                        self.config.diffusion.cg_tolerance
                    ));
                }
            }
            diffusion_report = Some(report);
        }
        self.time_s =
            if (target - self.time_s - dt).abs() <= 1e-9 * target.max(1.0) { target } else { self.time_s + dt };
        self.step += 1;
        if self.config.time.fixed_dt_s.is_none() && self.config.diffusion.integrator.is_implicit() {
            self.nominal_dt = (self.nominal_dt * self.config.time.dt_growth).min(self.config.time.dt_max_s);
        }
        Ok(StepReport { step: self.step, time_s: self.time_s, diffusion: diffusion_report })
    }
}
