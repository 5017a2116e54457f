//! `workbench study`: what accuracy costs in time (issue 5).
//!
//! Part 1 sweeps the numerical settings against the exact solutions of docs/model.md §10 — humidity in a
//! homogeneous disk (§10.1) and the stresses of radial drying (§10.3) — and records, for each
//! setting, its error and its wall time; the Pareto front (no other setting both faster and more
//! accurate) is marked. Part 2 runs one preset (D1) at several resolutions and seeds and sets
//! how far the crack metrics move with dx against how far they move with the random structure.
//! Results go to a CSV, a markdown report and a PNG plot of error against time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use crate::config::{parse_set, Preset};
use crate::outputs::atomic::write_atomically;
use crate::outputs::picture::write_png;
use crate::render::plot::{self, Marker};
use crate::solver::environment::Environment;
use crate::solver::mechanics::{Mechanics, SolveReport};
use crate::solver::verification::exact::{DiskDrying, TidalDisk};
use crate::solver::verification::{humidity_l2_error, radial_drying_errors, tidal_fundamentals};
use crate::solver::Simulation;

/// What the study runs and where it writes.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// The small sweep (under 2 minutes here) instead of the full one (under 30).
    pub quick: bool,
    pub presets_dir: PathBuf,
    pub out_dir: PathBuf,
    pub force: bool,
    /// Resolutions (mm) of part 2; default 2, 1.5 (quick) or 1, 0.5 (full).
    pub crack_dx_mm: Option<Vec<f64>>,
    /// Seeds of part 2: one count for every resolution, or one per resolution (`3,3,1` for
    /// dx = 1, 0.5, 0.25 mm); default 2 (quick) or 3 (full).
    pub seeds: Option<Vec<u32>>,
    /// Fracture laws of part 2 (`cracks.model` names); default both, the seed's first.
    pub crack_models: Option<Vec<String>>,
    /// `KEY=VALUE` overrides of part 2's D1 runs (`--set`), for example a law's option; the
    /// keys part 2 varies itself are refused ([`VARIED_BY_CRACK_PART`]).
    pub crack_sets: Vec<String>,
    /// Part 2 alone (`--cracks-only`): no accuracy sweep, so no `study.csv` or `study.png`.
    pub cracks_only: bool,
    pub quiet: bool,
}

/// The keys part 2 sets on every run, with the option that chooses each: a `--set` of one of
/// them would be overwritten, so it is refused.
pub const VARIED_BY_CRACK_PART: [(&str, &str); 3] =
    [("geometry.dx_mm", "--crack-dx"), ("seed", "--seeds"), ("cracks.model", "--crack-models")];

/// Which exact solution a point is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// docs/model.md §10.1: humidity of a homogeneous disk.
    Humidity,
    /// docs/model.md §10.3: stresses of a homogeneous disk under a radial drying profile.
    Stress,
    /// docs/model.md §10.5: the periodic state of a homogeneous disk under a square-wave tide.
    Tide,
}

impl Problem {
    pub fn name(self) -> &'static str {
        match self {
            Problem::Humidity => "humidity",
            Problem::Stress => "stress",
            Problem::Tide => "tide",
        }
    }
}

/// One measured setting.
#[derive(Clone, Debug)]
pub struct Point {
    pub problem: Problem,
    /// The setting this point varies ("dx", "h/dx", "kernel", …).
    pub varied: &'static str,
    /// The `--set` overrides that define it (on top of the study's base scene).
    pub sets: Vec<String>,
    pub dx_mm: f64,
    pub particles: usize,
    /// Humidity: largest relative L2 error of (h − h_b) over the checked Fourier numbers (%).
    /// Stress: RMS error beyond the two outer rows, of σ_θ(R) (%).
    pub error_pct: f64,
    /// Humidity: largest mean-humidity error (%). Stress: outer-row hoop stress error (%).
    pub surface_or_mean_pct: f64,
    /// Stress only: error of the stress at the centre (r < R/5), of σ_θ(R) (%).
    pub centre_pct: Option<f64>,
    /// Time steps (humidity) or solver iterations (stress).
    pub work: u64,
    pub wall_s: f64,
    /// Every solve reached its tolerance (no warnings).
    pub converged: bool,
    pub pareto: bool,
}

/// The Fourier numbers D·t/R² at which humidity is checked (docs/model.md §10.1).
pub const TAUS: [f64; 3] = [0.01, 0.05, 0.2];
/// The Fourier number of the drying profile the stress problem uses.
pub const STRESS_TAU: f64 = 0.02;

fn base_preset(presets_dir: &Path, sets: &[String]) -> Result<Preset> {
    let mut overrides = vec![parse_set("aggregates.pa=0")?, parse_set("effects=[\"diffusion\"]")?];
    for s in sets {
        overrides.push(parse_set(s)?);
    }
    Ok(Preset::load(&presets_dir.join("baseline.toml"), &overrides)?)
}

/// Runs one humidity setting to the last τ and measures it.
fn humidity_point(presets_dir: &Path, varied: &'static str, sets: Vec<String>) -> Result<Point> {
    let started = Instant::now();
    let config = base_preset(presets_dir, &sets)?.to_config();
    let r2_over_d = config.radius_m.powi(2) / config.dh_m2_per_s;
    let exact = DiskDrying::new(config.h0, config.h_boundary, 1e-3);
    let (h0, hb, dx_mm) = (config.h0, config.h_boundary, config.dx_m * 1e3);
    let mut sim = Simulation::new(config)?;
    let (mut worst_l2, mut worst_mean) = (0.0f64, 0.0f64);
    for tau in TAUS {
        sim.advance_to(tau * r2_over_d)?;
        worst_l2 = worst_l2.max(humidity_l2_error(&sim, &exact, tau));
        let want = exact.mean_humidity(tau);
        worst_mean = worst_mean.max(((sim.mean_humidity() - want) / (want - hb).max(1e-12 * (h0 - hb))).abs());
    }
    Ok(Point {
        problem: Problem::Humidity,
        varied,
        sets,
        dx_mm,
        particles: sim.particles().n_real,
        error_pct: worst_l2 * 100.0,
        surface_or_mean_pct: worst_mean * 100.0,
        centre_pct: None,
        work: sim.step_count(),
        wall_s: started.elapsed().as_secs_f64(),
        converged: sim.warnings().is_empty(),
        pareto: false,
    })
}

/// The mechanics of the homogeneous disk of a scene built from `sets` (on the study's base),
/// solved for the exact drying profile at `tau`; returns the scene, the mechanics and the
/// exact humidity used.
pub fn solve_radial_drying(
    presets_dir: &Path,
    sets: &[String],
    tau: f64,
) -> Result<(Simulation, Mechanics, DiskDrying, SolveReport)> {
    // The scene computes only the humidity: the drying profile here is the exact one, and the
    // mechanics (options from the preset) is built and solved on its own.
    let mut all = vec!["mechanics.max_iterations=200000".to_string()];
    all.extend(sets.iter().cloned());
    let config = base_preset(presets_dir, &all)?.to_config();
    let options = config.mechanics;
    let sim = Simulation::new(config)?;
    let c = sim.config();
    let mut m = sim.build_mechanics(options);
    let exact_h = DiskDrying::new(c.h0, c.h_boundary, 1e-3);
    let p = sim.particles();
    let h: Vec<f64> = (0..p.n_real).map(|i| exact_h.humidity(p.radius_of(i) / p.radius, tau)).collect();
    m.set_humidity(&h, c.h0);
    let report = m.solve();
    Ok((sim, m, exact_h, report))
}

fn stress_point(presets_dir: &Path, varied: &'static str, sets: Vec<String>) -> Result<Point> {
    let started = Instant::now();
    let (sim, m, exact_h, report) = solve_radial_drying(presets_dir, &sets, STRESS_TAU)?;
    let wall_s = started.elapsed().as_secs_f64();
    let e = radial_drying_errors(&sim, &m, &exact_h, STRESS_TAU);
    Ok(Point {
        problem: Problem::Stress,
        varied,
        sets,
        dx_mm: sim.config().dx_m * 1e3,
        particles: sim.particles().n_real,
        error_pct: e.rms * 100.0,
        surface_or_mean_pct: e.surface_hoop * 100.0,
        centre_pct: Some(e.centre * 100.0),
        work: report.iterations as u64,
        wall_s,
        converged: report.converged,
        pareto: false,
    })
}

fn sets(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// The settings of part 1: (problem, what varies, overrides).
pub fn sweep(quick: bool) -> Vec<(Problem, &'static str, Vec<String>)> {
    use Problem::*;
    let mut v = Vec::new();
    let dxs: &[&str] = if quick { &["2", "1", "0.5"] } else { &["2", "1", "0.5", "0.25"] };
    for dx in dxs {
        v.push((Humidity, "dx", sets(&[&format!("geometry.dx_mm={dx}")])));
    }
    // Every other sweep is at dx = 1 mm, one setting changed at a time.
    let at = "geometry.dx_mm=1";
    let ratios: &[&str] = if quick { &["1.2", "2.0"] } else { &["1.2", "1.5", "2.0"] };
    for r in ratios {
        v.push((Humidity, "h/dx", sets(&[at, &format!("geometry.h_over_dx={r}")])));
    }
    v.push((Humidity, "kernel", sets(&[at, "numerics.kernel=\"cubic_spline\""])));
    v.push((Humidity, "kernel", sets(&[at, "numerics.kernel_correction=false"])));
    // The seed's two-step operator, with the boundaries it is defined for.
    v.push((
        Humidity,
        "operator",
        sets(&[at, "numerics.diffusion_operator=\"two_step\"", "numerics.boundary=\"ghost_ring\""]),
    ));
    v.push((
        Humidity,
        "operator",
        sets(&[
            at,
            "numerics.diffusion_operator=\"two_step\"",
            "numerics.boundary=\"fixed_surface\"",
            "numerics.integrator=\"explicit_euler\"",
        ]),
    ));
    v.push((Humidity, "boundary", sets(&[at, "numerics.boundary=\"ghost_ring\""])));
    v.push((Humidity, "boundary", sets(&[at, "numerics.boundary=\"fixed_surface\""])));
    v.push((Humidity, "time step", sets(&[at, "numerics.integrator=\"explicit_euler\""])));
    v.push((Humidity, "time step", sets(&[at, "numerics.dt_max_s=3600"])));
    v.push((Humidity, "time step", sets(&[at, "numerics.dt_s=86400"])));
    v.push((Humidity, "time step", sets(&[at, "numerics.integrator=\"implicit_euler\""])));
    if !quick {
        v.push((
            Humidity,
            "time step",
            sets(&[at, "numerics.integrator=\"implicit_euler\"", "numerics.dt_max_s=3600"]),
        ));
        v.push((Humidity, "time step", sets(&[at, "numerics.dt_max_s=21600"])));
    }
    let mdx: &[&str] = if quick { &["2", "1", "0.5"] } else { &["2", "1", "0.5", "0.25"] };
    for dx in mdx {
        v.push((Stress, "dx", sets(&[&format!("geometry.dx_mm={dx}"), "mechanics.tolerance=1e-8"])));
    }
    for tol in ["1e-3", "1e-4", "1e-6"] {
        v.push((Stress, "tolerance", sets(&[at, &format!("mechanics.tolerance={tol}")])));
    }
    v.push((Stress, "h/dx", sets(&[at, "mechanics.tolerance=1e-8", "geometry.h_over_dx=2.0"])));
    v.push((Stress, "solver", sets(&[at, "mechanics.tolerance=1e-8", "mechanics.coarse_blocks=0"])));
    v.push((
        Stress,
        "solver",
        sets(&["geometry.dx_mm=2", "mechanics.solver=\"dynamic_relaxation\"", "cracks.model=\"strength\""]),
    ));
    v.push((Stress, "solver", sets(&[at, "mechanics.solver=\"dynamic_relaxation\"", "cracks.model=\"strength\""])));
    // The tide (issue 14): the spacing at the preset's 48 steps a tide, then the steps a tide
    // at 1 mm.
    let tide_dxs: &[&str] = if quick { &["2", "1"] } else { &["2", "1", "0.5"] };
    for dx in tide_dxs {
        v.push((Tide, "dx", sets(&[&format!("geometry.dx_mm={dx}")])));
    }
    if !quick {
        for n in ["12", "24", "96"] {
            v.push((Tide, "time step", sets(&[at, &format!("environment.steps_per_period={n}")])));
        }
        v.push((Tide, "time step", sets(&[at, "numerics.integrator=\"implicit_euler\""])));
    }
    v
}

/// Tides the tide problem runs before it samples one (docs/model.md §10.5).
pub const TIDE_SETTLE_PERIODS: usize = 8;

/// The tide problem's scene on the study's base: a square wave, wet half of each period,
/// between 1.0 and 0.75, from the mean 0.875 (so that no slow mode of the disk is stirred).
const TIDE_SETS: [&str; 6] = [
    "environment.kind=\"tidal\"",
    "environment.wet_fraction=0.5",
    "environment.humidity_wet=1.0",
    "environment.humidity_dry=0.75",
    "drying.h0=0.875",
    "drying.t_end_days=10",
];

/// Runs one tidal setting into its periodic state, samples one period and measures the
/// fundamental's amplitude against the exact periodic state of the disk.
fn tide_point(presets_dir: &Path, varied: &'static str, sets: Vec<String>) -> Result<Point> {
    let started = Instant::now();
    let mut all: Vec<String> = TIDE_SETS.iter().map(|s| s.to_string()).collect();
    all.extend(sets.iter().cloned());
    let config = base_preset(presets_dir, &all)?.to_config();
    let Some(Environment::Tidal(tide)) = config.environment.clone() else {
        anyhow::bail!("the tide problem needs a tide");
    };
    let samples = config.time.steps_per_period.max(1);
    let exact = TidalDisk::new(config.radius_m, config.dh_m2_per_s, tide.period_s);
    let surface = tide.fundamental_amplitude();
    let dx_mm = config.dx_m * 1e3;
    let mut sim = Simulation::new(config)?;
    let amplitudes = tidal_fundamentals(&mut sim, tide.period_s, TIDE_SETTLE_PERIODS, samples)?;
    let p = sim.particles();
    let (mut worst, mut outer, mut outer_count) = (0.0f64, 0.0, 0);
    let outer_row = p.radius - p.dx;
    for (i, amplitude) in amplitudes.iter().enumerate() {
        let r = p.radius_of(i);
        if p.radius - r > 3.0 * exact.penetration_depth_m() {
            continue;
        }
        let error = (amplitude - surface * exact.amplitude_ratio(r / p.radius)) / surface;
        worst = worst.max(error.abs());
        if r > outer_row {
            outer += error;
            outer_count += 1;
        }
    }
    Ok(Point {
        problem: Problem::Tide,
        varied,
        sets,
        dx_mm,
        particles: p.n_real,
        error_pct: worst * 100.0,
        surface_or_mean_pct: 100.0 * outer / outer_count.max(1) as f64,
        centre_pct: None,
        work: sim.step_count(),
        wall_s: started.elapsed().as_secs_f64(),
        converged: sim.warnings().is_empty(),
        pareto: false,
    })
}

/// Marks the points no other point of the same problem beats in both time and error.
pub fn mark_pareto(points: &mut [Point]) {
    let snapshot: Vec<(Problem, f64, f64)> = points.iter().map(|p| (p.problem, p.wall_s, p.error_pct)).collect();
    for (i, p) in points.iter_mut().enumerate() {
        p.pareto = !snapshot.iter().enumerate().any(|(j, &(prob, t, e))| {
            j != i && prob == p.problem && t <= p.wall_s && e <= p.error_pct && (t < p.wall_s || e < p.error_pct)
        });
    }
}

/// Part 2: the crack metrics of one run.
#[derive(Clone, Debug)]
pub struct CrackRun {
    /// The fracture law (`cracks.model`), as the preset names it.
    pub model: String,
    pub dx_mm: f64,
    pub seed: u32,
    pub particles: usize,
    pub failed_fraction: f64,
    pub damaged_fraction: f64,
    pub cracked_fraction: f64,
    pub dissipated_energy_j_per_m: f64,
    pub crack_count: usize,
    /// Skeleton length of the counted cracks (mm).
    pub crack_length_mm: f64,
    pub crack_spanning_tree_mm: f64,
    pub dominant_cracks: usize,
    pub crack_width_mean_um: f64,
    pub crack_width_max_um: f64,
    /// Equilibria solved and their CG iterations over the run (the humidity solves' are not
    /// counted).
    pub equilibria: u64,
    pub mechanics_iterations: u64,
    pub wall_s: f64,
}

/// What one crack run varies: the fracture law, the spacing and the random structure.
struct CrackCase<'a> {
    model: &'a str,
    dx_mm: f64,
    seed: u32,
}

/// The preset of one crack run, checked (a bad law or spacing is an error naming the key).
fn crack_preset(presets_dir: &Path, preset: &str, case: &CrackCase, extra: &[String]) -> Result<Preset> {
    let mut overrides = vec![
        parse_set(&format!("geometry.dx_mm={}", case.dx_mm))?,
        parse_set(&format!("seed={}", case.seed))?,
        parse_set(&format!("cracks.model=\"{}\"", case.model))?,
    ];
    for s in extra {
        overrides.push(parse_set(s)?);
    }
    Ok(Preset::load(&presets_dir.join(format!("{preset}.toml")), &overrides)?)
}

fn crack_run(presets_dir: &Path, preset: &str, case: &CrackCase, extra: &[String]) -> Result<CrackRun> {
    let started = Instant::now();
    let preset = crack_preset(presets_dir, preset, case, extra)?;
    let mut sim = Simulation::new(preset.to_config())?;
    while sim.step()?.is_some() {}
    let m = sim.metrics();
    let counts = sim.counts();
    Ok(CrackRun {
        model: case.model.to_string(),
        dx_mm: case.dx_mm,
        seed: case.seed,
        particles: sim.particles().n_real,
        failed_fraction: m.failed_fraction.unwrap_or(0.0),
        damaged_fraction: m.damaged_fraction.unwrap_or(0.0),
        cracked_fraction: m.cracked_fraction.unwrap_or(0.0),
        dissipated_energy_j_per_m: m.dissipated_energy_j_per_m.unwrap_or(0.0),
        crack_count: m.crack_count.unwrap_or(0),
        crack_length_mm: m.crack_length_mm.unwrap_or(0.0),
        crack_spanning_tree_mm: m.crack_spanning_tree_mm.unwrap_or(0.0),
        dominant_cracks: m.dominant_cracks.unwrap_or(0),
        crack_width_mean_um: m.crack_width_mean_um.unwrap_or(0.0),
        crack_width_max_um: m.crack_width_max_um.unwrap_or(0.0),
        equilibria: counts.mechanics_solves,
        mechanics_iterations: counts.mechanics_iterations,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Everything the study measured.
pub struct StudyResult {
    pub points: Vec<Point>,
    pub cracks: Vec<CrackRun>,
    /// The preset and the overrides of part 2.
    pub crack_scene: String,
    pub wall_s: f64,
}

/// The study's output files in its directory.
struct StudyFiles {
    /// Part 1, the accuracy sweep: its points and their error-against-cost plot.
    points_csv: PathBuf,
    plot: PathBuf,
    /// Part 2, the crack table, and the report of both parts.
    cracks_csv: PathBuf,
    markdown: PathBuf,
}

impl StudyFiles {
    fn in_dir(dir: &Path) -> Self {
        StudyFiles {
            points_csv: dir.join("study.csv"),
            plot: dir.join("study.png"),
            cracks_csv: dir.join("cracks.csv"),
            markdown: dir.join("study.md"),
        }
    }

    /// The sweep's files, which `--cracks-only` neither writes nor replaces.
    fn sweep(&self) -> [&PathBuf; 2] {
        [&self.points_csv, &self.plot]
    }

    /// The files a study writes: all four, or with `cracks_only` the crack table and report.
    fn written(&self, cracks_only: bool) -> Vec<&PathBuf> {
        let mut files = vec![&self.cracks_csv, &self.markdown];
        if !cracks_only {
            files.extend(self.sweep());
        }
        files
    }
}

/// Runs the study and writes `study.csv`, `cracks.csv`, `study.md` and `study.png` into the
/// output directory (refusing to replace them without `force`); with `cracks_only`, only
/// `cracks.csv` and `study.md`, into a directory without an earlier sweep's files.
pub fn run(options: &StudyOptions) -> Result<StudyResult> {
    let started = Instant::now();
    let files = StudyFiles::in_dir(&options.out_dir);
    if options.cracks_only {
        // The sweep's files of an earlier full study would sit beside a study.md that no longer
        // describes them; --cracks-only does not write them, so it may not replace them either.
        if let Some(stale) = files.sweep().into_iter().find(|p| p.exists()) {
            anyhow::bail!(
                "{} belongs to an earlier full study that --cracks-only would not replace; \
                 choose another --out or move it away",
                stale.display()
            );
        }
    }
    if !options.force {
        if let Some(existing) = files.written(options.cracks_only).into_iter().find(|p| p.exists()) {
            anyhow::bail!("{} exists; pass --force to replace the study's outputs", existing.display());
        }
    }
    std::fs::create_dir_all(&options.out_dir)
        .with_context(|| format!("--out {}: cannot create the directory", options.out_dir.display()))?;
    let say = |s: &str| {
        if !options.quiet {
            eprintln!("{s}");
        }
    };
    // Part 2's plan first, so that a bad law or spacing is refused before part 1 runs: D1, full
    // drying (quick: a week), per fracture law, resolution and seed.
    let dxs =
        options.crack_dx_mm.clone().unwrap_or_else(|| if options.quick { vec![2.0, 1.5] } else { vec![1.0, 0.5] });
    let seeds = seeds_per_dx(options.seeds.as_deref(), dxs.len(), if options.quick { 2 } else { 3 })?;
    let models = options.crack_models.clone().unwrap_or_else(|| vec!["strength".into(), "crack_band".into()]);
    let mut extra: Vec<String> = if options.quick { sets(&["drying.t_end_days=7"]) } else { Vec::new() };
    for set in &options.crack_sets {
        let (key, _) = parse_set(set).with_context(|| format!("study --set {set}"))?;
        if let Some((_, option)) = VARIED_BY_CRACK_PART.iter().find(|(varied, _)| *varied == key) {
            anyhow::bail!("study --set {set}: the crack part sets {key} on every run itself; choose it with {option}");
        }
        extra.push(set.clone());
    }
    let crack_scene = format!("D1 {}", extra.join(" ")).trim().to_string();
    for model in &models {
        for &dx_mm in &dxs {
            crack_preset(&options.presets_dir, "D1", &CrackCase { model, dx_mm, seed: 1 }, &extra)
                .with_context(|| format!("study crack part: --crack-models {model}, --crack-dx {dx_mm}"))?;
        }
    }
    let plan = if options.cracks_only { Vec::new() } else { sweep(options.quick) };
    let mut points = Vec::new();
    for (k, (problem, varied, sets)) in plan.into_iter().enumerate() {
        let label = sets.join(" ");
        let point = match problem {
            Problem::Humidity => humidity_point(&options.presets_dir, varied, sets),
            Problem::Stress => stress_point(&options.presets_dir, varied, sets),
            Problem::Tide => tide_point(&options.presets_dir, varied, sets),
        }
        .with_context(|| format!("study point {label}"))?;
        say(&format!(
            "[{:>2}] {:<8} {:<52} error {:>8.3} %  {:>7.2} s",
            k + 1,
            problem.name(),
            label,
            point.error_pct,
            point.wall_s
        ));
        points.push(point);
    }
    mark_pareto(&mut points);

    let mut cracks = Vec::new();
    for model in &models {
        for (&dx, &n_seeds) in dxs.iter().zip(&seeds) {
            for seed in 1..=n_seeds {
                let case = CrackCase { model, dx_mm: dx, seed };
                let r = crack_run(&options.presets_dir, "D1", &case, &extra)
                    .with_context(|| format!("study crack run {model}, dx = {dx} mm, seed {seed}"))?;
                say(&format!(
                    "[cracks] {model} dx {dx} mm seed {seed}: damaged {:.2} %, {:.3} J/m, {} cracks, {:.0} mm, {} dominant, \
                     {} mechanics CG iterations  {:.1} s",
                    r.damaged_fraction * 100.0,
                    r.dissipated_energy_j_per_m,
                    r.crack_count,
                    r.crack_length_mm,
                    r.dominant_cracks,
                    r.mechanics_iterations,
                    r.wall_s
                ));
                cracks.push(r);
            }
        }
    }
    let result = StudyResult { points, cracks, crack_scene, wall_s: started.elapsed().as_secs_f64() };
    write_atomically(&files.cracks_csv, cracks_csv(&result.cracks).as_bytes())?;
    write_atomically(&files.markdown, markdown(&result, options.quick).as_bytes())?;
    if !options.cracks_only {
        write_atomically(&files.points_csv, points_csv(&result.points).as_bytes())?;
        let (w, h, rgb) = error_plot(&result.points);
        write_png(&files.plot, &rgb, w, h)?;
    }
    say(&format!("study: {:.0} s; wrote {}", result.wall_s, options.out_dir.display()));
    Ok(result)
}

/// The CSV header of `study.csv`.
pub const POINTS_HEADER: &str =
    "problem,varied,settings,dx_mm,particles,error_pct,surface_or_mean_pct,centre_pct,work,wall_s,converged,pareto";

pub fn points_csv(points: &[Point]) -> String {
    let mut out = format!("{POINTS_HEADER}\n");
    for p in points {
        let _ = writeln!(
            out,
            "{},{},\"{}\",{},{},{:.6},{:.6},{},{},{:.4},{},{}",
            p.problem.name(),
            p.varied,
            p.sets.join(" ").replace('"', "'"),
            p.dx_mm,
            p.particles,
            p.error_pct,
            p.surface_or_mean_pct,
            p.centre_pct.map(|c| format!("{c:.6}")).unwrap_or_default(),
            p.work,
            p.wall_s,
            p.converged,
            p.pareto
        );
    }
    out
}

/// The CSV header of `cracks.csv`.
pub const CRACKS_HEADER: &str = "model,dx_mm,seed,particles,failed_fraction,damaged_fraction,cracked_fraction,\
dissipated_energy_j_per_m,crack_count,crack_length_mm,crack_spanning_tree_mm,dominant_cracks,crack_width_mean_um,\
crack_width_max_um,equilibria,mechanics_iterations,wall_s";

pub fn cracks_csv(runs: &[CrackRun]) -> String {
    let mut out = format!("{CRACKS_HEADER}\n");
    for r in runs {
        let _ = writeln!(
            out,
            "{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{:.3},{:.3},{},{:.4},{:.4},{},{},{:.3}",
            r.model,
            r.dx_mm,
            r.seed,
            r.particles,
            r.failed_fraction,
            r.damaged_fraction,
            r.cracked_fraction,
            r.dissipated_energy_j_per_m,
            r.crack_count,
            r.crack_length_mm,
            r.crack_spanning_tree_mm,
            r.dominant_cracks,
            r.crack_width_mean_um,
            r.crack_width_max_um,
            r.equilibria,
            r.mechanics_iterations,
            r.wall_s
        );
    }
    out
}

/// The seeds of each resolution: one count for all, or one per resolution.
fn seeds_per_dx(given: Option<&[u32]>, resolutions: usize, default: u32) -> Result<Vec<u32>> {
    match given {
        None => Ok(vec![default; resolutions]),
        Some([n]) => Ok(vec![*n; resolutions]),
        Some(list) if list.len() == resolutions => Ok(list.to_vec()),
        Some(list) => anyhow::bail!(
            "--seeds: {} counts for {resolutions} resolutions (allowed: one count for all, or one per --crack-dx)",
            list.len()
        ),
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// Per fracture law and crack metric: the spread across seeds at each dx and the change of the
/// mean across dx.
pub struct MetricSpread {
    pub model: String,
    pub name: &'static str,
    /// (dx, seeds, mean, sd) per resolution, in the order run.
    pub by_dx: Vec<(f64, usize, f64, f64)>,
    /// Largest change of the mean between resolutions.
    pub resolution_shift: f64,
    /// Change of the mean between the two finest resolutions, relative to the coarser of them
    /// (%): what issue 13 asks to stay below 10 % from 0.5 to 0.25 mm.
    pub finest_change_pct: Option<f64>,
    /// Largest standard deviation across seeds at one resolution.
    pub seed_sd: f64,
}

type Metric = (&'static str, fn(&CrackRun) -> f64);

/// The metrics of the crack table, in its order.
const CRACK_METRICS: [Metric; 13] = [
    ("failed fraction (%)", |r| r.failed_fraction * 100.0),
    ("damaged fraction (%)", |r| r.damaged_fraction * 100.0),
    ("cracked-through fraction (%)", |r| r.cracked_fraction * 100.0),
    ("dissipated energy (J/m)", |r| r.dissipated_energy_j_per_m),
    ("crack count", |r| r.crack_count as f64),
    ("crack length, skeleton (mm)", |r| r.crack_length_mm),
    ("spanning tree (mm)", |r| r.crack_spanning_tree_mm),
    ("dominant cracks", |r| r.dominant_cracks as f64),
    ("crack width mean (µm)", |r| r.crack_width_mean_um),
    ("crack width max (µm)", |r| r.crack_width_max_um),
    ("equilibria", |r| r.equilibria as f64),
    ("mechanics CG iterations", |r| r.mechanics_iterations as f64),
    ("wall time (s)", |r| r.wall_s),
];

/// The distinct values of `items`, in the order they first appear (the order the runs ran).
fn first_seen<T: PartialEq>(items: impl IntoIterator<Item = T>) -> Vec<T> {
    let mut out = Vec::new();
    for item in items {
        if !out.contains(&item) {
            out.push(item);
        }
    }
    out
}

pub fn crack_spreads(runs: &[CrackRun]) -> Vec<MetricSpread> {
    let mut out = Vec::new();
    for model in first_seen(runs.iter().map(|r| r.model.as_str())) {
        let of_model: Vec<&CrackRun> = runs.iter().filter(|r| r.model == model).collect();
        let dxs = first_seen(of_model.iter().map(|r| r.dx_mm));
        for (name, f) in CRACK_METRICS {
            let by_dx: Vec<(f64, usize, f64, f64)> = dxs
                .iter()
                .map(|&dx| {
                    let vals: Vec<f64> = of_model.iter().filter(|r| r.dx_mm == dx).map(|r| f(r)).collect();
                    let (m, s) = mean_sd(&vals);
                    (dx, vals.len(), m, s)
                })
                .collect();
            let means: Vec<f64> = by_dx.iter().map(|b| b.2).collect();
            let lo = means.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = means.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let seed_sd = by_dx.iter().map(|b| b.3).fold(0.0, f64::max);
            let mut by_size = by_dx.clone();
            by_size.sort_by(|a, b| b.0.total_cmp(&a.0));
            let finest_change_pct = match by_size.as_slice() {
                [.., coarser, finest] if coarser.2 != 0.0 => Some(100.0 * (finest.2 / coarser.2 - 1.0)),
                _ => None,
            };
            out.push(MetricSpread {
                model: model.to_string(),
                name,
                by_dx,
                resolution_shift: hi - lo,
                finest_change_pct,
                seed_sd,
            });
        }
    }
    out
}

pub fn markdown(result: &StudyResult, quick: bool) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Accuracy against cost ({} study{}, {:.0} s)\n",
        if quick { "quick" } else { "full" },
        if result.points.is_empty() { ", crack part only" } else { "" },
        result.wall_s
    );
    if !result.points.is_empty() {
        let _ = writeln!(
            md,
            "Errors against the exact solutions of docs/model.md §10; wall time on this machine for the whole \
             point (setup and solve). ★ marks the Pareto front (no other setting of the same problem is \
             both faster and more accurate); ✗ marks a setting whose solves did not all converge.\n"
        );
    }
    // Part 1's sections; none when it did not run (`--cracks-only`).
    let problems: &[Problem] =
        if result.points.is_empty() { &[] } else { &[Problem::Humidity, Problem::Stress, Problem::Tide] };
    for &problem in problems {
        let rows: Vec<&Point> = result.points.iter().filter(|p| p.problem == problem).collect();
        match problem {
            Problem::Humidity => {
                let _ = writeln!(md, "## Humidity in a homogeneous disk (docs/model.md §10.1), τ = 0.01, 0.05, 0.2\n");
                let _ = writeln!(
                    md,
                    "| | varied | settings | particles | L2 error (%) | mean error (%) | steps | wall (s) |"
                );
                let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|---:|");
            }
            Problem::Stress => {
                let _ = writeln!(md, "\n## Stresses under radial drying (docs/model.md §10.3), τ = {STRESS_TAU}\n");
                let _ = writeln!(
                    md,
                    "| | varied | settings | particles | RMS error (%) | outer-row hoop (%) | centre (%) | iterations | wall (s) |"
                );
                let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|---:|---:|");
            }
            Problem::Tide => {
                let _ = writeln!(
                    md,
                    "\n## A tide's periodic state (docs/model.md §10.5), {TIDE_SETTLE_PERIODS} tides to settle, then one sampled\n"
                );
                let _ = writeln!(
                    md,
                    "Error of the fundamental's amplitude against the disk's exact periodic state, over the \
                     depths 0–3δ, in % of the surface amplitude.\n"
                );
                let _ = writeln!(
                    md,
                    "| | varied | settings | particles | worst error (%) | outer row (%) | steps | wall (s) |"
                );
                let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|---:|");
            }
        }
        for p in rows {
            let star = match (p.pareto, p.converged) {
                (_, false) => "✗",
                (true, true) => "★",
                (false, true) => "",
            };
            let settings = p.sets.join(" ").replace('"', "");
            match problem {
                Problem::Humidity => {
                    let _ = writeln!(
                        md,
                        "| {star} | {} | `{settings}` | {} | {:.3} | {:.3} | {} | {:.2} |",
                        p.varied, p.particles, p.error_pct, p.surface_or_mean_pct, p.work, p.wall_s
                    );
                }
                Problem::Tide => {
                    let _ = writeln!(
                        md,
                        "| {star} | {} | `{settings}` | {} | {:.3} | {:+.3} | {} | {:.2} |",
                        p.varied, p.particles, p.error_pct, p.surface_or_mean_pct, p.work, p.wall_s
                    );
                }
                Problem::Stress => {
                    let _ = writeln!(
                        md,
                        "| {star} | {} | `{settings}` | {} | {:.3} | {:+.2} | {:.3} | {} | {:.2} |",
                        p.varied,
                        p.particles,
                        p.error_pct,
                        p.surface_or_mean_pct,
                        p.centre_pct.unwrap_or(f64::NAN),
                        p.work,
                        p.wall_s
                    );
                }
            }
        }
    }
    let _ = writeln!(md, "\n## Crack metrics: resolution against random structure (`{}`)\n", result.crack_scene);
    let spreads = crack_spreads(&result.cracks);
    for model in first_seen(spreads.iter().map(|sp| sp.model.as_str())) {
        let rows: Vec<&MetricSpread> = spreads.iter().filter(|sp| sp.model == model).collect();
        let _ = writeln!(md, "### `cracks.model = \"{model}\"`\n");
        let _ = write!(md, "| metric |");
        for (dx, n, _, _) in &rows[0].by_dx {
            let _ = write!(md, " dx {dx} mm ({n} seeds) |");
        }
        let _ = writeln!(md, " change with dx | finest step (%) | sd across seeds |");
        let _ = writeln!(md, "|---|{}---:|---:|---:|", "---:|".repeat(rows[0].by_dx.len()));
        for sp in rows {
            let _ = write!(md, "| {} |", sp.name);
            for (_, _, m, sd) in &sp.by_dx {
                let _ = write!(md, " {} ± {} |", significant(*m), significant(*sd));
            }
            let change = sp.finest_change_pct.map_or(String::from("–"), |c| format!("{c:+.1}"));
            let _ = writeln!(md, " {} | {change} | {} |", significant(sp.resolution_shift), significant(sp.seed_sd));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "A difference between two schemes is real when it exceeds both the change with dx \
         (discretisation) and about two standard deviations across seeds (random structure). \
         \"finest step\" is the change of the mean between the two finest spacings."
    );
    md
}

/// Four significant figures, without an exponent for the magnitudes of the crack table.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
    format!("{x:.decimals$}")
}

/// The families of settings the plot colours, in legend order.
const FAMILIES: [&str; 8] = ["dx", "h/dx", "kernel", "operator", "boundary", "time step", "tolerance", "solver"];

/// Error against wall time, one panel per problem, the Pareto front joined and ringed.
pub fn error_plot(points: &[Point]) -> (usize, usize, Vec<u8>) {
    let markers: Vec<Marker> = points
        .iter()
        .map(|p| Marker {
            panel: match p.problem {
                Problem::Humidity => 0,
                Problem::Stress => 1,
                Problem::Tide => 2,
            },
            wall_s: p.wall_s,
            error_pct: p.error_pct,
            family: FAMILIES.iter().position(|f| *f == p.varied).unwrap_or(0),
            pareto: p.pareto,
        })
        .collect();
    plot::error_against_time(
        &["humidity: L2 error (%)", "stress: RMS error (%)", "tide: amplitude error (%)"],
        &FAMILIES,
        &markers,
    )
}
