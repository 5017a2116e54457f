//! The Rerun recording of a run (SPEC §14): particles with their fields as real data columns,
//! the static phase map and aggregate outlines, metric series, a parameter log and a default
//! blueprint. Lengths in mm, y negated so the viewer's y-down 2D view shows +y up.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, Tabs, TextLogView, TimeSeriesView, Vertical};
use rerun::external::arrow::array::{ArrayRef, Float32Array, UInt8Array};
use rerun::{AnyValues, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, TextLog};

use crate::colormap;
use crate::preset::Preset;
use crate::run::{LogLevel, Observer, RunOutcome, RunStatus};
use crate::solver::{Simulation, StepMetrics};

/// Rerun application id (SPEC §14).
pub const APPLICATION_ID: &str = "workbench";

/// Where a recording goes.
#[derive(Clone, Debug, Default)]
pub struct SinkSpec {
    /// Write an `.rrd` file here.
    pub save: Option<PathBuf>,
    /// Replace an existing file.
    pub force: bool,
}

/// The temporary file a recording is written to until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

/// Refuses to start a run whose recording would replace an existing file without `--force`.
pub fn check_destination(path: &Path, force: bool) -> Result<()> {
    if path.extension().and_then(|e| e.to_str()) != Some("rrd") {
        bail!("--save {}: a recording file must end in .rrd", path.display());
    }
    if path.exists() && !force {
        bail!(
            "--save {}: the file exists; pass --force to replace it (the old file stays until the new one is complete)",
            path.display()
        );
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!("--save {}: directory {} does not exist", path.display(), dir.display());
        }
    }
    Ok(())
}

/// The default layout: humidity beside the damage-and-cracks view (with cracking) and the
/// stress and phase maps, the metric plots and the log below.
pub fn default_blueprint(with_stress: bool, with_cracks: bool) -> Blueprint {
    let humidity = Spatial2DView::new("Humidity").with_origin("/").with_contents(["/sim/particles", "/sim/aggregates"]);
    let phases = Spatial2DView::new("Phases").with_origin("/").with_contents(["/sim/phase_map", "/sim/aggregates"]);
    let mut views: Vec<rerun::blueprint::ContainerLike> = vec![humidity.into()];
    if with_cracks {
        views.push(
            Spatial2DView::new("Damage and cracks")
                .with_origin("/")
                .with_contents(["/sim/phase_map", "/sim/aggregates", "/sim/damage", "/sim/cracks"])
                .into(),
        );
    }
    if with_stress {
        let stress = Spatial2DView::new("Max principal stress")
            .with_origin("/")
            .with_contents(["/sim/stress_map", "/sim/aggregates"]);
        views.push(Tabs::new([stress.into(), phases.into()]).into());
    } else {
        views.push(phases.into());
    }
    let plots = Vertical::new([
        TimeSeriesView::new("Metrics").with_origin("/stats").into(),
        TextLogView::new("Log").with_origin("/log").into(),
    ]);
    Blueprint::new(Vertical::new([Horizontal::new(views).into(), plots.into()]).with_row_shares([0.65, 0.35]))
}

/// Writes the recording of one run.
pub struct RerunObserver {
    spec: SinkSpec,
    rec: Option<RecordingStream>,
    h_boundary: f64,
    h0: f64,
    /// Particle positions in viewer coordinates (mm, y up).
    positions: Vec<[f32; 2]>,
    radius_mm: f32,
    /// Stress that maps to the ends of the stress colour scale (MPa).
    stress_scale_mpa: f64,
}

impl RerunObserver {
    pub fn new(spec: SinkSpec) -> Result<Self> {
        if let Some(path) = &spec.save {
            check_destination(path, spec.force)?;
        }
        Ok(RerunObserver {
            spec,
            rec: None,
            h_boundary: 0.0,
            h0: 1.0,
            positions: Vec::new(),
            radius_mm: 0.0,
            stress_scale_mpa: 1.0,
        })
    }

    fn rec(&self) -> &RecordingStream {
        self.rec.as_ref().expect("recording started")
    }
}

fn f32_column(values: impl Iterator<Item = f64>) -> ArrayRef {
    Arc::new(Float32Array::from_iter_values(values.map(|v| v as f32)))
}

impl Observer for RerunObserver {
    fn start(&mut self, preset: &Preset, sim: &Simulation) -> Result<()> {
        let config = sim.config();
        self.h_boundary = config.h_boundary;
        self.h0 = config.h0;
        let builder = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(preset.name.clone())
            .with_default_blueprint(default_blueprint(config.effects.shrinkage, config.effects.cracking));
        let rec = match &self.spec.save {
            Some(path) => {
                let partial = partial_path(path);
                builder.save(&partial).with_context(|| format!("cannot write {}", partial.display()))?
            }
            None => builder.buffered()?,
        };
        // Wall-clock timestamps would make two runs of one preset differ byte for byte.
        rec.set_log_time_enabled(false);
        // Log lines before the first step belong to step 0; without a time they would be
        // static, and each static line would replace the one before.
        rec.set_time_sequence("step", 0);
        rec.set_duration_secs("sim_time", 0.0);

        let p = sim.particles();
        let n = p.n_real;
        let positions: Vec<[f32; 2]> = (0..n).map(|i| [(p.x[i] * 1e3) as f32, (-p.y[i] * 1e3) as f32]).collect();
        let radius = (0.5 * p.dx * 1e3) as f32;
        let phases: Vec<u8> = sim.phases().iter().map(|&ph| ph as u8).collect();
        self.positions = positions.clone();
        self.radius_mm = radius;
        // The stress colours span ± the largest phase strength (2 MPa at the defaults).
        let m = &config.materials;
        self.stress_scale_mpa = [m.mortar.tensile_strength_pa, m.itz.tensile_strength_pa]
            .into_iter()
            .flatten()
            .fold(0.0, f64::max)
            .max(1e5)
            * 1e-6;
        rec.log_static("/sim/particles", &Points2D::new(positions.clone()).with_radii([radius]))?;
        rec.log_static(
            "/sim/particles",
            &AnyValues::default()
                .with_component_from_data("phase", Arc::new(UInt8Array::from(phases.clone())) as ArrayRef),
        )?;
        rec.log_static(
            "/sim/phase_map",
            &Points2D::new(positions).with_radii([radius]).with_colors(phases.iter().map(|&ph| {
                let c = colormap::phase_color(ph);
                rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
            })),
        )?;
        let outlines: Vec<Vec<[f32; 2]>> = sim
            .meso()
            .aggregates
            .iter()
            .map(|a| {
                (0..=64)
                    .map(|k| {
                        let t = k as f64 / 64.0 * std::f64::consts::TAU;
                        [((a.x + a.radius * t.cos()) * 1e3) as f32, (-(a.y + a.radius * t.sin()) * 1e3) as f32]
                    })
                    .collect()
            })
            .collect();
        rec.log_static(
            "/sim/aggregates",
            &LineStrips2D::new(outlines).with_colors([rerun::Color::from_rgb(20, 20, 20)]).with_radii([0.08f32]),
        )?;
        self.rec = Some(rec);
        Ok(())
    }

    fn record(&mut self, sim: &Simulation, metrics: &StepMetrics) -> Result<()> {
        let rec = self.rec();
        rec.set_time_sequence("step", metrics.step as i64);
        rec.set_duration_secs("sim_time", metrics.sim_time_s);
        let h = sim.humidity();
        let (hb, h0) = (self.h_boundary, self.h0);
        let colors = h.iter().map(|&v| {
            let c = colormap::humidity_color(v, hb, h0);
            rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
        });
        rec.log("/sim/particles", &Points2D::update_fields().with_colors(colors))?;
        rec.log(
            "/sim/particles",
            &AnyValues::default().with_component_from_data("humidity", f32_column(h.iter().copied())),
        )?;
        rec.log("/stats/mean_humidity", &Scalars::single(metrics.mean_humidity))?;
        if let Some(m) = sim.mechanics() {
            let s = m.stress();
            let principal = m.max_principal_stress();
            rec.log(
                "/sim/particles",
                &AnyValues::default()
                    .with_component_from_data("stress_xx", f32_column(s.iter().map(|v| v[0] * 1e-6)))
                    .with_component_from_data("stress_yy", f32_column(s.iter().map(|v| v[1] * 1e-6)))
                    .with_component_from_data("stress_xy", f32_column(s.iter().map(|v| v[2] * 1e-6)))
                    .with_component_from_data("max_principal_stress", f32_column(principal.iter().map(|v| v * 1e-6))),
            )?;
            let scale = self.stress_scale_mpa;
            let colors = principal.iter().map(|&p| {
                let c = colormap::stress_color(p * 1e-6, scale);
                rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
            });
            rec.log(
                "/sim/stress_map",
                &Points2D::new(self.positions.iter().copied()).with_radii([self.radius_mm]).with_colors(colors),
            )?;
        }
        if let Some(damage) = sim.damage() {
            rec.log(
                "/sim/particles",
                &AnyValues::default()
                    .with_component_from_data("damage", Arc::new(Float32Array::from(damage.clone())) as ArrayRef),
            )?;
            let failed: Vec<[f32; 2]> =
                damage.iter().zip(&self.positions).filter(|(d, _)| **d > 0.5).map(|(_, p)| *p).collect();
            rec.log(
                "/sim/damage",
                &Points2D::new(failed).with_radii([self.radius_mm]).with_colors([rerun::Color::from_rgb(200, 30, 30)]),
            )?;
            let positions = &self.positions;
            if let Some(cracks) = sim.cracks_cached() {
                let strips: Vec<[[f32; 2]; 2]> = cracks
                    .cracks
                    .iter()
                    .flat_map(|c| c.segments.iter().map(|&(a, b)| [positions[a as usize], positions[b as usize]]))
                    .collect();
                rec.log(
                    "/sim/cracks",
                    &LineStrips2D::new(strips)
                        .with_radii([0.5 * self.radius_mm])
                        .with_colors([rerun::Color::from_rgb(255, 230, 0)]),
                )?;
            }
        }
        for (path, value) in [
            ("/stats/failed_fraction", metrics.failed_fraction),
            ("/stats/crack_count", metrics.crack_count.map(|c| c as f64)),
            ("/stats/crack_length_mm", metrics.crack_length_mm),
            ("/stats/dominant_cracks", metrics.dominant_cracks.map(|c| c as f64)),
            ("/stats/max_principal_stress_mpa", metrics.max_principal_stress_mpa),
            ("/stats/mechanics/equilibria", metrics.equilibria.map(|c| c as f64)),
            ("/stats/mechanics/iterations", metrics.mechanics_iterations.map(|c| c as f64)),
            ("/stats/mechanics/worst_residual", metrics.worst_residual),
        ] {
            if let Some(v) = value {
                rec.log(path, &Scalars::single(v))?;
            }
        }
        Ok(())
    }

    fn log(&mut self, level: LogLevel, text: &str) {
        if let Some(rec) = &self.rec {
            let level = match level {
                LogLevel::Info => rerun::TextLogLevel::INFO,
                LogLevel::Warn => rerun::TextLogLevel::WARN,
                LogLevel::Error => rerun::TextLogLevel::ERROR,
            };
            // A log line failing to queue must not stop the run; the file still closes cleanly.
            rec.log("/log", &TextLog::new(text).with_level(level)).ok();
        }
    }

    fn finish(&mut self, _sim: &Simulation, outcome: &RunOutcome) -> Result<()> {
        let Some(rec) = self.rec.take() else { return Ok(()) };
        let status = match outcome.status {
            RunStatus::Completed => "completed",
            RunStatus::Interrupted => "interrupted",
        };
        rec.log(
            "/log",
            &TextLog::new(format!(
                "run {status}: {} steps, {:.3} days simulated, {:.2} s wall",
                outcome.steps,
                outcome.sim_time_s / 86_400.0,
                outcome.timing.total.as_secs_f64()
            ))
            .with_level(rerun::TextLogLevel::INFO),
        )?;
        rec.flush_blocking().ok();
        // Dropping the last handle closes the file sink, which writes the footer and joins its
        // writer thread: only then is the file complete.
        drop(rec);
        if let Some(path) = &self.spec.save {
            let partial = partial_path(path);
            std::fs::rename(&partial, path)
                .with_context(|| format!("cannot move {} to {}", partial.display(), path.display()))?;
        }
        Ok(())
    }
}
