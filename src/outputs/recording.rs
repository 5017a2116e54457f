//! The Rerun recording of a run (docs/model.md §14): particles with their fields as real data
//! columns, the static phase map and aggregate outlines, metric series, a parameter log and a
//! default layout ([`super::blueprint`]).
//!
//! Everything under `/sim` is in the solver's frame — x to the right, y up, lengths in mm —
//! positions, stress components, crack segments and outlines alike, as in the CSV and VTK
//! exports. The viewer's 2D view draws y downwards, so `/sim` carries a static transform that
//! mirrors y for display only: what a reader gets from the file is the solver's frame.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use rerun::external::arrow::array::{ArrayRef, Float32Array, UInt8Array};
use rerun::{
    AnyValues, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, TextLog, Transform3D,
};

use super::atomic::partial_path;
use super::blueprint::{self, Layout};
use super::{LogLevel, Observer, RunOutcome};
use crate::config::Preset;
use crate::render::colormap;
use crate::solver::units::{MM_PER_M, MPA_PER_PA, SECONDS_PER_DAY, UM_PER_M};
use crate::solver::{Effect, Simulation, StepMetrics};

/// Rerun application id (docs/model.md §14).
pub const APPLICATION_ID: &str = "workbench";

/// The standard address of a local viewer (what `rerun` listens on by default).
pub const DEFAULT_VIEWER_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Where a recording goes: a file, a running viewer, or both.
#[derive(Clone, Debug, Default)]
pub struct SinkSpec {
    /// Write an `.rrd` file here.
    pub save: Option<PathBuf>,
    /// Replace an existing file.
    pub force: bool,
    /// Stream to the viewer at this gRPC URL.
    pub connect: Option<String>,
    /// Start a viewer (`rerun` on PATH) and stream to it.
    pub spawn: bool,
    /// Recording name shown in the viewer (default: the preset's name).
    pub name: Option<String>,
}

impl SinkSpec {
    pub fn is_empty(&self) -> bool {
        self.save.is_none() && self.connect.is_none() && !self.spawn
    }
}

/// Starts a viewer for `--spawn`, with a clear error when `rerun` is missing, and returns the
/// URL to stream to.
pub fn spawn_viewer() -> Result<String> {
    let on_path = std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|dir| dir.join("rerun").is_file()))
        .unwrap_or(false);
    if !on_path {
        bail!("--spawn needs the Rerun viewer `rerun` on PATH: pip install \"rerun-sdk==0.36.3\" (or use --connect to a running viewer)");
    }
    let info = rerun::spawn(&rerun::SpawnOptions { wait_for_bind: true, ..Default::default() })
        .map_err(|e| anyhow::anyhow!("--spawn: could not start the viewer: {e}"))?;
    Ok(format!("rerun+http://127.0.0.1:{}/proxy", info.port))
}

/// Whether something accepts TCP connections at the host and port of a viewer URL.
fn viewer_reachable(url: &str) -> bool {
    use std::net::ToSocketAddrs;
    let authority = url.split("://").nth(1).unwrap_or(url).split('/').next().unwrap_or("");
    authority
        .to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .is_some_and(|addr| std::net::TcpStream::connect_timeout(&addr, std::time::Duration::from_millis(500)).is_ok())
}

/// Claims `FILE.rrd.partial` for this run: creating it fails if another run is writing the
/// same recording (or a crashed run left it behind), so two runs never share a file.
fn claim_partial(path: &Path) -> Result<PathBuf> {
    let partial = partial_path(path);
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&partial) {
        Ok(_) => Ok(partial),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => bail!(
            "--save {}: {} exists: another run is writing this recording, or an interrupted one left it (remove it if no run is active)",
            path.display(),
            partial.display()
        ),
        Err(e) => Err(e).with_context(|| format!("cannot create {}", partial.display())),
    }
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

/// The streams of one recording: one to the file, one to the viewer, sharing a recording id.
/// They are separate so that a viewer that never answers cannot hold up the file: the file
/// stream is closed (footer written) on its own, and a stuck viewer stream is let go of in the
/// background.
struct Streams {
    file: Option<RecordingStream>,
    viewer: Option<RecordingStream>,
}

impl Streams {
    fn each(&self) -> impl Iterator<Item = &RecordingStream> {
        self.file.iter().chain(self.viewer.iter())
    }
    fn log<AS: ?Sized + rerun::AsComponents>(&self, path: &str, what: &AS) -> rerun::RecordingStreamResult<()> {
        for r in self.each() {
            r.log(path, what)?;
        }
        Ok(())
    }
    fn log_static<AS: ?Sized + rerun::AsComponents>(&self, path: &str, what: &AS) -> rerun::RecordingStreamResult<()> {
        for r in self.each() {
            r.log_static(path, what)?;
        }
        Ok(())
    }
    fn set_time(&self, step: i64, sim_time_s: f64) {
        for r in self.each() {
            r.set_time_sequence("step", step);
            r.set_duration_secs("sim_time", sim_time_s);
        }
    }
}

/// Segments of each aggregate outline.
const OUTLINE_SEGMENTS: usize = 64;

/// The smallest stress at the ends of the stress colour scale (a scene without strengths).
const MIN_STRESS_SCALE_PA: f64 = 1e5;

/// Writes the recording of one run.
pub struct RerunObserver {
    spec: SinkSpec,
    rec: Option<Streams>,
    h_boundary: f64,
    h0: f64,
    /// Particle positions in viewer coordinates (mm, y up).
    positions: Vec<[f32; 2]>,
    radius_mm: f32,
    /// Stress that maps to the ends of the stress colour scale (MPa).
    stress_scale_mpa: f64,
    /// The viewer streamed to, if any.
    viewer_url: Option<String>,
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
            viewer_url: None,
        })
    }

    fn rec(&self) -> &Streams {
        self.rec.as_ref().expect("recording started")
    }
}

fn f32_column(values: impl Iterator<Item = f64>) -> ArrayRef {
    Arc::new(Float32Array::from_iter_values(values.map(|v| v as f32)))
}

impl RerunObserver {
    /// The intact strength of every particle, once (docs/model.md §7.7): a column of
    /// `/sim/particles` in MPa (NaN where a particle never fails) and, when the scene draws a
    /// scatter, `/sim/strength_map`, the flaws coloured from the weakest to the strongest.
    fn log_strength(&self, rec: &Streams, strength_mpa: &[f64], phases: &[u8], scattered: bool) -> Result<()> {
        rec.log_static(
            "/sim/particles",
            &AnyValues::default()
                .with_component_from_data("tensile_strength", f32_column(strength_mpa.iter().copied())),
        )?;
        if !scattered {
            return Ok(());
        }
        // (f64::min and max pass over the NaN of the particles that never fail.)
        let (lo, hi) =
            strength_mpa.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let colors = strength_mpa.iter().zip(phases).map(|(&v, &ph)| {
            let c = if v.is_nan() {
                colormap::phase_color(ph)
            } else {
                colormap::viridis((v - lo) / (hi - lo).max(f64::MIN_POSITIVE))
            };
            rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
        });
        rec.log_static(
            "/sim/strength_map",
            &Points2D::new(self.positions.iter().copied()).with_radii([self.radius_mm]).with_colors(colors),
        )?;
        Ok(())
    }
}

impl Observer for RerunObserver {
    fn start(&mut self, preset: &Preset, sim: &Simulation) -> Result<()> {
        let config = sim.config();
        // One colour scale for the whole run, whatever the environment does.
        (self.h_boundary, self.h0) = config.humidity_scale();
        let name = self.spec.name.clone().unwrap_or_else(|| preset.name.clone());
        let id = rerun::external::re_log_types::RecordingId::random();
        let builder = || RecordingStreamBuilder::new(APPLICATION_ID).recording_id(id.clone());
        let file = match &self.spec.save {
            Some(path) => {
                let partial = claim_partial(path)?;
                Some(builder().save(&partial).with_context(|| format!("cannot write {}", partial.display()))?)
            }
            None => None,
        };
        let url = if self.spec.spawn { Some(spawn_viewer()?) } else { self.spec.connect.clone() };
        let viewer = match &url {
            Some(url) => {
                let uri = url.parse().map_err(|e| {
                    anyhow::anyhow!("--connect {url}: not a Rerun gRPC URL ({e}); e.g. {DEFAULT_VIEWER_URL}")
                })?;
                if !viewer_reachable(url) {
                    eprintln!(
                        "warning: no viewer is listening at {url}; the run goes on (and any file is still written)"
                    );
                }
                let rec = builder().buffered()?;
                rec.set_sinks((rerun::sink::GrpcSink::new(uri),));
                Some(rec)
            }
            None => None,
        };
        self.viewer_url = url;
        let rec = Streams { file, viewer };
        let p = sim.particles();
        // The views show the disk and one spacing around it.
        // The scene draws flaws: a map of them and its tab (docs/model.md §7.7).
        let scattered = config.effects.contains(Effect::Cracking) && config.fracture.scatter.cov > 0.0;
        let layout = Layout {
            with_stress: config.effects.contains(Effect::Shrinkage),
            with_cracks: config.effects.contains(Effect::Cracking),
            with_time_dependence: config.effects.contains(Effect::Creep) || config.effects.contains(Effect::Ageing),
            with_flaws: scattered,
            half_extent_mm: (p.radius + p.dx) * MM_PER_M,
        };
        let layout = blueprint::build(layout)?;
        for r in rec.each() {
            // Wall-clock timestamps would make two runs of one preset differ byte for byte.
            r.set_log_time_enabled(false);
            // The name the viewer lists the recording under (the preset, or the watch run).
            r.send_recording_name(name.clone())?;
            layout.send(r);
        }
        // Log lines before the first step belong to step 0; without a time they would be
        // static, and each static line would replace the one before.
        rec.set_time(0, 0.0);

        let n = p.n_real;
        let positions: Vec<[f32; 2]> =
            (0..n).map(|i| [(p.x[i] * MM_PER_M) as f32, (p.y[i] * MM_PER_M) as f32]).collect();
        let radius = (0.5 * p.dx * MM_PER_M) as f32;
        let phases: Vec<u8> = sim.phases().iter().map(|&ph| ph as u8).collect();
        self.positions = positions.clone();
        self.radius_mm = radius;
        // The stress colours span ± the largest phase strength (2 MPa at the defaults).
        let m = &config.materials;
        self.stress_scale_mpa = [m.mortar.tensile_strength_pa, m.itz.tensile_strength_pa]
            .into_iter()
            .flatten()
            .fold(0.0, f64::max)
            .max(MIN_STRESS_SCALE_PA)
            * MPA_PER_PA;
        // Display only: mirror y so that the y-down 2D view shows the solver's +y up.
        rec.log_static("/sim", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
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
        if let Some(strength) = super::intact_strength_mpa(sim) {
            self.log_strength(&rec, &strength, &phases, scattered)?;
        }
        let outlines: Vec<Vec<[f32; 2]>> = sim
            .meso()
            .aggregates
            .iter()
            .map(|a| {
                (0..=OUTLINE_SEGMENTS)
                    .map(|k| {
                        let t = k as f64 / OUTLINE_SEGMENTS as f64 * std::f64::consts::TAU;
                        [((a.x + a.radius * t.cos()) * MM_PER_M) as f32, ((a.y + a.radius * t.sin()) * MM_PER_M) as f32]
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
        rec.set_time(metrics.step as i64, metrics.sim_time_s);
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
        if let Some(h_env) = metrics.environment_humidity {
            rec.log("/stats/environment_humidity", &Scalars::single(h_env))?;
        }
        if let Some(m) = sim.mechanics() {
            let s = m.stress();
            let principal = m.max_principal_stress();
            rec.log(
                "/sim/particles",
                &AnyValues::default()
                    .with_component_from_data("stress_xx", f32_column(s.iter().map(|v| v[0] * MPA_PER_PA)))
                    .with_component_from_data("stress_yy", f32_column(s.iter().map(|v| v[1] * MPA_PER_PA)))
                    .with_component_from_data("stress_xy", f32_column(s.iter().map(|v| v[2] * MPA_PER_PA)))
                    .with_component_from_data("stress_zz", f32_column(m.stress_zz().iter().map(|v| v * MPA_PER_PA)))
                    .with_component_from_data(
                        "max_principal_stress",
                        f32_column(principal.iter().map(|v| v * MPA_PER_PA)),
                    ),
            )?;
            let scale = self.stress_scale_mpa;
            let colors = principal.iter().map(|&p| {
                let c = colormap::stress_color(p * MPA_PER_PA, scale);
                rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
            });
            rec.log(
                "/sim/stress_map",
                &Points2D::new(self.positions.iter().copied()).with_radii([self.radius_mm]).with_colors(colors),
            )?;
        }
        if let Some(damage) = sim.damage() {
            let mut columns = AnyValues::default()
                .with_component_from_data("damage", Arc::new(Float32Array::from(damage.clone())) as ArrayRef);
            if let Some(e) = sim.dissipated_energy_j_per_m2() {
                columns = columns.with_component_from_data("dissipated_energy_j_per_m2", f32_column(e.into_iter()));
            }
            // The crack band's opening per particle (µm, infinite once cracked through; docs/model.md §7.8).
            if let Some(w) = sim.crack_openings_m() {
                columns =
                    columns.with_component_from_data("crack_opening_um", f32_column(w.iter().map(|w| w * UM_PER_M)));
            }
            rec.log("/sim/particles", &columns)?;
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
                    .flat_map(|c| c.skeleton_links.iter().map(|&(a, b)| [positions[a as usize], positions[b as usize]]))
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
            ("/stats/damaged_fraction", metrics.damaged_fraction),
            ("/stats/cracked_fraction", metrics.cracked_fraction),
            ("/stats/dissipated_energy_j_per_m", metrics.dissipated_energy_j_per_m),
            ("/stats/crack_width_mean_um", metrics.crack_width_mean_um),
            ("/stats/crack_width_max_um", metrics.crack_width_max_um),
            ("/stats/radial_surface_share", metrics.radial_surface_share),
            ("/stats/lattice_axis_share", metrics.lattice_axis_share),
            ("/stats/crack_count", metrics.crack_count.map(|c| c as f64)),
            ("/stats/crack_length_mm", metrics.crack_length_mm),
            ("/stats/crack_spanning_tree_mm", metrics.crack_spanning_tree_mm),
            ("/stats/dominant_cracks", metrics.dominant_cracks.map(|c| c as f64)),
            ("/stats/max_principal_stress_mpa", metrics.max_principal_stress_mpa),
            ("/stats/max_axial_stress_mpa", metrics.max_axial_stress_mpa),
            ("/stats/axial_crack_share", metrics.axial_crack_share),
            ("/stats/ageing/youngs_factor", metrics.youngs_factor),
            ("/stats/ageing/strength_factor", metrics.strength_factor),
            ("/stats/modulus_factor", metrics.modulus_factor),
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
            // One entry holding each line as an instance: the Log view shows every line as its
            // own row (a long block such as the parameters stays readable at any cursor
            // position), and a reader gets the whole block in one row. A line failing to queue
            // must not stop the run; the file still closes cleanly.
            let lines: Vec<&str> = text.lines().collect();
            let entry = TextLog::update_fields()
                .with_many_text(lines.iter().copied())
                .with_many_level(std::iter::repeat_n(level, lines.len()));
            rec.log("/log", &entry).ok();
        }
    }

    fn finish(&mut self, _sim: &Simulation, outcome: &RunOutcome) -> Result<()> {
        let Some(rec) = self.rec.take() else { return Ok(()) };
        let status = outcome.status.word();
        rec.log(
            "/log",
            &TextLog::new(format!(
                "run {status}: {} steps, {:.3} days simulated, {:.2} s wall",
                outcome.steps,
                outcome.sim_time_s / SECONDS_PER_DAY,
                outcome.timing.total.as_secs_f64()
            ))
            .with_level(rerun::TextLogLevel::INFO),
        )?;
        // Dropping the file stream closes its sink, which writes the footer and joins its writer
        // thread: only then is the file complete.
        drop(rec.file);
        // A viewer that is not listening makes the flush fail after its timeout; the file is
        // unaffected, so this is a warning. The stuck stream is dropped in the background (its
        // drop would wait for the viewer forever).
        if let Some(viewer) = rec.viewer {
            match viewer.flush_with_timeout(std::time::Duration::from_secs(5)) {
                Ok(()) => drop(viewer),
                Err(e) => {
                    let url = self.viewer_url.clone().unwrap_or_default();
                    let warning = format!("the viewer at {url} did not receive the whole recording ({e})");
                    eprintln!("warning: {warning}");
                    std::thread::spawn(move || drop(viewer));
                }
            }
        }
        if let Some(path) = &self.spec.save {
            let partial = partial_path(path);
            std::fs::rename(&partial, path)
                .with_context(|| format!("cannot move {} to {}", partial.display(), path.display()))?;
        }
        Ok(())
    }
}
