//! `workbench study`: what accuracy costs in time (issue 5).
//!
//! Part 1 sweeps the numerical settings against the exact solutions of SPEC §10 — humidity in a
//! homogeneous disk (§10.1) and the stresses of radial drying (§10.3) — and records, for each
//! setting, its error and its wall time; the Pareto front (no other setting both faster and more
//! accurate) is marked. Part 2 runs one preset (D1) at several resolutions and seeds and sets
//! how far the crack metrics move with dx against how far they move with the random structure.
//! Results go to a CSV, a markdown report and a PNG plot of error against time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use crate::canvas::Canvas;
use crate::export::write_atomically;
use crate::preset::{parse_set, Preset};
use crate::solver::exact::{DiskDrying, RadialStress};
use crate::solver::mechanics::{Mechanics, SolveReport};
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
    /// Seeds of part 2; default 2 (quick) or 3 (full).
    pub seeds: Option<u32>,
    pub quiet: bool,
}

/// Which exact solution a point is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// SPEC §10.1: humidity of a homogeneous disk.
    Humidity,
    /// SPEC §10.3: stresses of a homogeneous disk under a radial drying profile.
    Stress,
}

impl Problem {
    pub fn name(self) -> &'static str {
        match self {
            Problem::Humidity => "humidity",
            Problem::Stress => "stress",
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

/// The Fourier numbers D·t/R² at which humidity is checked (SPEC §10.1).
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

/// Relative L2 error of (h − h_b) against the exact solution at τ.
pub fn humidity_l2_error(sim: &Simulation, exact: &DiskDrying, tau: f64) -> f64 {
    let p = sim.particles();
    let hb = sim.config().h_boundary;
    let (mut num, mut den) = (0.0, 0.0);
    for (i, h) in sim.humidity().iter().enumerate() {
        let e = exact.humidity(p.radius_of(i) / p.radius, tau) - hb;
        num += (h - hb - e).powi(2);
        den += e * e;
    }
    (num / den).sqrt()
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

/// Errors of the radial-drying stresses (SPEC §10.3), relative to the exact σ_θ(R).
///
/// The lattice disk's surface is a staircase: ring averages (one ring per particle row) are
/// compared with the exact σ_r(r), σ_θ(r); pointwise errors beyond the two outer rows as an
/// RMS, and deeper than 2 mm as a maximum.
#[derive(Clone, Copy, Debug)]
pub struct StressErrors {
    /// Largest ring-average error of σ_θ and σ_r beyond the two outermost rows.
    pub profile: f64,
    /// Ring-average hoop stress of the outermost row, relative to the exact value there (signed).
    pub surface_hoop: f64,
    /// Mean stress inside r < R/5 against the exact centre value (σ_r = σ_θ there).
    pub centre: f64,
    /// Largest pointwise error deeper than 2 mm.
    pub pointwise_deep: f64,
    /// RMS pointwise error beyond the two outermost rows.
    pub rms: f64,
}

/// Measures the stresses of `mechanics` (solved for the humidity `exact_h` at τ on the
/// homogeneous disk of `sim`) against the exact solution.
pub fn radial_drying_errors(sim: &Simulation, mechanics: &Mechanics, exact_h: &DiskDrying, tau: f64) -> StressErrors {
    let c = sim.config();
    let p = sim.particles();
    let r_disk = p.radius;
    let mat = c.materials.mortar;
    let (alpha, h0) = (c.alpha, c.h0);
    let exact = RadialStress::new(r_disk, mat.youngs_modulus_pa, mat.poisson_ratio, |r| {
        -alpha * (h0 - exact_h.humidity(r / r_disk, tau))
    });
    let scale = exact.stress(r_disk).1;
    let rows = (r_disk / p.dx).ceil() as usize + 1;
    // Per row: Σ σ_r, Σ σ_θ, Σ exact σ_r, Σ exact σ_θ, count.
    let mut ring = vec![[0.0f64; 5]; rows];
    let (mut deep, mut sq, mut count) = (0.0f64, 0.0, 0.0);
    let (mut centre_sum, mut centre_exact, mut centre_n) = (0.0, 0.0, 0.0);
    for i in 0..p.n_real {
        let r = p.radius_of(i);
        let s = mechanics.stress()[i];
        let (cos, sin) = if r > 0.0 { (p.x[i] / r, p.y[i] / r) } else { (1.0, 0.0) };
        let sr = s[0] * cos * cos + s[1] * sin * sin + 2.0 * s[2] * sin * cos;
        let st = s[0] * sin * sin + s[1] * cos * cos - 2.0 * s[2] * sin * cos;
        let (er, et) = exact.stress(r);
        let row = ((r_disk - r) / p.dx).floor() as usize;
        for (k, v) in [sr, st, er, et, 1.0].into_iter().enumerate() {
            ring[row][k] += v;
        }
        let err = (st - et).abs().max((sr - er).abs()) / scale;
        if r < r_disk - 2e-3 {
            deep = deep.max(err);
        }
        if row >= 2 {
            sq += ((st - et).powi(2) + (sr - er).powi(2)) / (scale * scale);
            count += 2.0;
        }
        if r < r_disk / 5.0 {
            centre_sum += 0.5 * (sr + st);
            centre_exact += 0.5 * (er + et);
            centre_n += 1.0;
        }
    }
    let profile = ring[2..]
        .iter()
        .filter(|v| v[4] > 0.0)
        .map(|v| ((v[1] - v[3]).abs().max((v[0] - v[2]).abs())) / v[4] / scale)
        .fold(0.0, f64::max);
    StressErrors {
        profile,
        surface_hoop: (ring[0][1] - ring[0][3]) / ring[0][3],
        centre: ((centre_sum - centre_exact) / centre_n / scale).abs(),
        pointwise_deep: deep,
        rms: (sq / count).sqrt(),
    }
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
    v.push((Stress, "solver", sets(&["geometry.dx_mm=2", "mechanics.solver=\"dynamic_relaxation\""])));
    v.push((Stress, "solver", sets(&[at, "mechanics.solver=\"dynamic_relaxation\""])));
    v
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
    pub dx_mm: f64,
    pub seed: u32,
    pub particles: usize,
    pub failed_fraction: f64,
    pub crack_count: usize,
    pub crack_length_mm: f64,
    pub dominant_cracks: usize,
    pub wall_s: f64,
}

fn crack_run(presets_dir: &Path, preset: &str, dx_mm: f64, seed: u32, extra: &[String]) -> Result<CrackRun> {
    let started = Instant::now();
    let mut overrides = vec![parse_set(&format!("geometry.dx_mm={dx_mm}"))?, parse_set(&format!("seed={seed}"))?];
    for s in extra {
        overrides.push(parse_set(s)?);
    }
    let preset = Preset::load(&presets_dir.join(format!("{preset}.toml")), &overrides)?;
    let mut sim = Simulation::new(preset.to_config())?;
    while sim.step()?.is_some() {}
    let m = sim.metrics();
    Ok(CrackRun {
        dx_mm,
        seed,
        particles: sim.particles().n_real,
        failed_fraction: m.failed_fraction.unwrap_or(0.0),
        crack_count: m.crack_count.unwrap_or(0),
        crack_length_mm: m.crack_length_mm.unwrap_or(0.0),
        dominant_cracks: m.dominant_cracks.unwrap_or(0),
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

/// Runs the study and writes `study.csv`, `cracks.csv`, `study.md` and `study.png` into the
/// output directory (refusing to replace them without `force`).
pub fn run(options: &StudyOptions) -> Result<StudyResult> {
    let started = Instant::now();
    let outputs = ["study.csv", "cracks.csv", "study.md", "study.png"].map(|f| options.out_dir.join(f));
    if !options.force {
        if let Some(existing) = outputs.iter().find(|p| p.exists()) {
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
    let plan = sweep(options.quick);
    let mut points = Vec::new();
    for (k, (problem, varied, sets)) in plan.into_iter().enumerate() {
        let label = sets.join(" ");
        let point = match problem {
            Problem::Humidity => humidity_point(&options.presets_dir, varied, sets),
            Problem::Stress => stress_point(&options.presets_dir, varied, sets),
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

    // Part 2: D1, full drying, at each resolution and seed (quick: a week of drying).
    let dxs =
        options.crack_dx_mm.clone().unwrap_or_else(|| if options.quick { vec![2.0, 1.5] } else { vec![1.0, 0.5] });
    let seeds = options.seeds.unwrap_or(if options.quick { 2 } else { 3 });
    let extra: Vec<String> = if options.quick { sets(&["drying.t_end_days=7"]) } else { Vec::new() };
    let crack_scene = format!("D1 {}", extra.join(" ")).trim().to_string();
    let mut cracks = Vec::new();
    for &dx in &dxs {
        for seed in 1..=seeds {
            let r = crack_run(&options.presets_dir, "D1", dx, seed, &extra)
                .with_context(|| format!("study crack run dx = {dx} mm, seed {seed}"))?;
            say(&format!(
                "[cracks] dx {dx} mm seed {seed}: failed {:.2} %, {} cracks, {:.0} mm, {} dominant  {:.1} s",
                r.failed_fraction * 100.0,
                r.crack_count,
                r.crack_length_mm,
                r.dominant_cracks,
                r.wall_s
            ));
            cracks.push(r);
        }
    }
    let result = StudyResult { points, cracks, crack_scene, wall_s: started.elapsed().as_secs_f64() };
    write_atomically(&outputs[0], points_csv(&result.points).as_bytes())?;
    write_atomically(&outputs[1], cracks_csv(&result.cracks).as_bytes())?;
    write_atomically(&outputs[2], markdown(&result, options.quick).as_bytes())?;
    let (w, h, rgb) = plot(&result.points);
    crate::picture::write_png(&outputs[3], &rgb, w, h)?;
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

pub fn cracks_csv(runs: &[CrackRun]) -> String {
    let mut out =
        String::from("dx_mm,seed,particles,failed_fraction,crack_count,crack_length_mm,dominant_cracks,wall_s\n");
    for r in runs {
        let _ = writeln!(
            out,
            "{},{},{},{:.6},{},{:.3},{},{:.3}",
            r.dx_mm,
            r.seed,
            r.particles,
            r.failed_fraction,
            r.crack_count,
            r.crack_length_mm,
            r.dominant_cracks,
            r.wall_s
        );
    }
    out
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// Per crack metric: the spread across seeds at each dx and the change of the mean across dx.
pub struct MetricSpread {
    pub name: &'static str,
    /// (dx, mean, sd) per resolution, in the order run.
    pub by_dx: Vec<(f64, f64, f64)>,
    /// Largest change of the mean between resolutions.
    pub resolution_shift: f64,
    /// Largest standard deviation across seeds at one resolution.
    pub seed_sd: f64,
}

pub fn crack_spreads(runs: &[CrackRun]) -> Vec<MetricSpread> {
    let mut dxs: Vec<f64> = Vec::new();
    for r in runs {
        if !dxs.contains(&r.dx_mm) {
            dxs.push(r.dx_mm);
        }
    }
    type Metric = (&'static str, fn(&CrackRun) -> f64);
    let metrics: [Metric; 4] = [
        ("failed fraction (%)", |r| r.failed_fraction * 100.0),
        ("crack count", |r| r.crack_count as f64),
        ("crack length (mm)", |r| r.crack_length_mm),
        ("dominant cracks", |r| r.dominant_cracks as f64),
    ];
    metrics
        .iter()
        .map(|(name, f)| {
            let by_dx: Vec<(f64, f64, f64)> = dxs
                .iter()
                .map(|&dx| {
                    let vals: Vec<f64> = runs.iter().filter(|r| r.dx_mm == dx).map(f).collect();
                    let (m, s) = mean_sd(&vals);
                    (dx, m, s)
                })
                .collect();
            let means: Vec<f64> = by_dx.iter().map(|b| b.1).collect();
            let lo = means.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = means.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let seed_sd = by_dx.iter().map(|b| b.2).fold(0.0, f64::max);
            MetricSpread { name, by_dx, resolution_shift: hi - lo, seed_sd }
        })
        .collect()
}

pub fn markdown(result: &StudyResult, quick: bool) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Accuracy against cost ({} study, {:.0} s)\n",
        if quick { "quick" } else { "full" },
        result.wall_s
    );
    let _ = writeln!(
        md,
        "Errors against the exact solutions of SPEC §10; wall time on this machine for the whole \
         point (setup and solve). ★ marks the Pareto front (no other setting of the same problem is \
         both faster and more accurate); ✗ marks a setting whose solves did not all converge.\n"
    );
    for problem in [Problem::Humidity, Problem::Stress] {
        let rows: Vec<&Point> = result.points.iter().filter(|p| p.problem == problem).collect();
        match problem {
            Problem::Humidity => {
                let _ = writeln!(md, "## Humidity in a homogeneous disk (SPEC §10.1), τ = 0.01, 0.05, 0.2\n");
                let _ = writeln!(
                    md,
                    "| | varied | settings | particles | L2 error (%) | mean error (%) | steps | wall (s) |"
                );
                let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|---:|");
            }
            Problem::Stress => {
                let _ = writeln!(md, "\n## Stresses under radial drying (SPEC §10.3), τ = {STRESS_TAU}\n");
                let _ = writeln!(
                    md,
                    "| | varied | settings | particles | RMS error (%) | outer-row hoop (%) | centre (%) | iterations | wall (s) |"
                );
                let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|---:|---:|");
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
    if let Some(first) = spreads.first() {
        let _ = write!(md, "| metric |");
        for (dx, _, _) in &first.by_dx {
            let _ = write!(md, " dx {dx} mm (mean ± sd) |");
        }
        let _ = writeln!(md, " change with dx | sd across seeds |");
        let _ = writeln!(md, "|---|{}---:|---:|", "---:|".repeat(first.by_dx.len()));
        for s in &spreads {
            let _ = write!(md, "| {} |", s.name);
            for (_, m, sd) in &s.by_dx {
                let _ = write!(md, " {m:.2} ± {sd:.2} |");
            }
            let _ = writeln!(md, " {:.2} | {:.2} |", s.resolution_shift, s.seed_sd);
        }
        let _ = writeln!(
            md,
            "\nA difference between two schemes is real when it exceeds both the change with dx \
             (discretisation) and about two standard deviations across seeds (random structure)."
        );
    }
    md
}

/// Error against wall time, log–log, one panel per problem; the Pareto front joined and ringed.
pub fn plot(points: &[Point]) -> (usize, usize, Vec<u8>) {
    const PW: usize = 520;
    const PH: usize = 380;
    const ML: usize = 70;
    const MT: usize = 50;
    const MB: usize = 60;
    const GAP: usize = 40;
    let (w, h) = (ML + PW + GAP + ML + PW + 30, MT + PH + MB + 60);
    let mut c = Canvas::new(w, h);
    let families = ["dx", "h/dx", "kernel", "operator", "boundary", "time step", "tolerance", "solver"];
    let colours: [[u8; 3]; 8] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [23, 190, 207],
    ];
    let black = [20, 20, 20];
    let grey = [215, 215, 215];
    for (k, problem) in [Problem::Humidity, Problem::Stress].into_iter().enumerate() {
        let left = ML + k * (PW + GAP + ML);
        let pts: Vec<&Point> =
            points.iter().filter(|p| p.problem == problem && p.wall_s > 0.0 && p.error_pct > 0.0).collect();
        if pts.is_empty() {
            continue;
        }
        let lg = |v: f64| v.log10();
        let (mut t0, mut t1, mut e0, mut e1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in &pts {
            t0 = t0.min(lg(p.wall_s));
            t1 = t1.max(lg(p.wall_s));
            e0 = e0.min(lg(p.error_pct));
            e1 = e1.max(lg(p.error_pct));
        }
        let (t0, t1, e0, e1) =
            (t0.floor(), t1.ceil().max(t0.floor() + 1.0), e0.floor(), e1.ceil().max(e0.floor() + 1.0));
        let to_px = |t: f64, e: f64| -> (i64, i64) {
            let x = left as f64 + (lg(t) - t0) / (t1 - t0) * PW as f64;
            let y = MT as f64 + (1.0 - (lg(e) - e0) / (e1 - e0)) * PH as f64;
            (x.round() as i64, y.round() as i64)
        };
        // Decade grid and labels.
        let mut d = t0;
        while d <= t1 + 1e-9 {
            let x = left as f64 + (d - t0) / (t1 - t0) * PW as f64;
            c.rect(x as i64, MT as i64, 1, PH as i64, grey);
            c.text(x as i64 - 12, (MT + PH + 8) as i64, 1, &decade_label(d), black);
            d += 1.0;
        }
        let mut d = e0;
        while d <= e1 + 1e-9 {
            let y = MT as f64 + (1.0 - (d - e0) / (e1 - e0)) * PH as f64;
            c.rect(left as i64, y as i64, PW as i64, 1, grey);
            c.text(left as i64 - 52, y as i64 - 4, 1, &decade_label(d), black);
            d += 1.0;
        }
        // Frame.
        c.rect(left as i64, MT as i64, PW as i64, 1, black);
        c.rect(left as i64, (MT + PH) as i64, PW as i64, 1, black);
        c.rect(left as i64, MT as i64, 1, PH as i64, black);
        c.rect((left + PW) as i64, MT as i64, 1, PH as i64 + 1, black);
        let title = match problem {
            Problem::Humidity => "humidity: L2 error (%)",
            Problem::Stress => "stress: RMS error (%)",
        };
        c.text(left as i64, 16, 2, title, black);
        c.text((left + PW / 2 - 44) as i64, (MT + PH + 24) as i64, 1, "wall time (s)", black);
        // Pareto front.
        let mut front: Vec<&&Point> = pts.iter().filter(|p| p.pareto).collect();
        front.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
        for pair in front.windows(2) {
            c.line(to_px(pair[0].wall_s, pair[0].error_pct), to_px(pair[1].wall_s, pair[1].error_pct), black);
        }
        for p in &pts {
            let fam = families.iter().position(|f| *f == p.varied).unwrap_or(0);
            let (x, y) = to_px(p.wall_s, p.error_pct);
            c.rect(x - 4, y - 4, 9, 9, colours[fam]);
            if p.pareto {
                ring(&mut c, x, y, 8, black);
            }
        }
    }
    // Legend.
    let mut x = ML as i64;
    let y = (MT + PH + MB) as i64;
    for (fam, col) in families.iter().zip(colours) {
        c.rect(x, y, 10, 10, col);
        c.text(x + 14, y + 1, 1, fam, black);
        x += 14 + 8 * fam.len() as i64 + 20;
    }
    ring(&mut c, x + 5, y + 5, 8, black);
    c.text(x + 18, y + 1, 1, "Pareto front", black);
    (w, h, c.px)
}

fn ring(c: &mut Canvas, x: i64, y: i64, r: i64, col: [u8; 3]) {
    for k in 0..64 {
        let a = k as f64 / 64.0 * std::f64::consts::TAU;
        let b = (k + 1) as f64 / 64.0 * std::f64::consts::TAU;
        let p = |t: f64| (x + (r as f64 * t.cos()).round() as i64, y + (r as f64 * t.sin()).round() as i64);
        c.line(p(a), p(b), col);
    }
}

fn decade_label(d: f64) -> String {
    let v = 10f64.powf(d);
    if (0.001..10_000.0).contains(&v) {
        let s = format!("{v}");
        s
    } else {
        format!("1e{d:.0}")
    }
}
