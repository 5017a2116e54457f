//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use workbench::config::{parse_set, Preset, PresetError};
use workbench::solver::verification::exact::DiskDrying;
use workbench::solver::{Simulation, SimulationConfig};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn presets_dir() -> PathBuf {
    repo().join("presets")
}

/// A shipped preset with `--set`-style overrides.
pub fn preset(name: &str, sets: &[&str]) -> Preset {
    let overrides: Vec<_> = sets.iter().map(|s| parse_set(s).expect("valid --set")).collect();
    Preset::load(&presets_dir().join(format!("{name}.toml")), &overrides).expect("preset loads")
}

/// A scene beside a measured record (docs/model.md §4.2): `dir/scene.toml` inherits the
/// baseline, with `[environment] kind = "table"` reading `rows` from `dir/record.csv` and
/// `extra` TOML after it; loaded with `--set`-style overrides.
pub fn record_preset(dir: &Path, rows: &str, extra: &str, sets: &[&str]) -> Result<Preset, PresetError> {
    std::fs::write(dir.join("record.csv"), rows).unwrap();
    let text = format!(
        "description = \"a measured record\"\ninherits = {:?}\n[environment]\nkind = \"table\"\n\
         file = \"record.csv\"\n{extra}",
        presets_dir().join("baseline.toml").display().to_string()
    );
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let overrides: Vec<_> = sets.iter().map(|s| parse_set(s).expect("valid --set")).collect();
    Preset::load(&dir.join("scene.toml"), &overrides)
}

pub fn config(name: &str, sets: &[&str]) -> SimulationConfig {
    preset(name, sets).to_config()
}

/// The 16 schemes of the seed's Table 2.
pub fn schemes() -> Vec<String> {
    workbench::commands::run_all::schemes()
}

/// Relative L2 error of (h − h_b) against the exact disk solution at Fourier number τ.
pub fn relative_l2_error(sim: &Simulation, exact: &DiskDrying, tau: f64) -> f64 {
    workbench::solver::verification::humidity_l2_error(sim, exact, tau)
}

/// The workbench binary.
pub fn workbench() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_workbench"));
    c.current_dir(repo());
    c
}

/// `rerun` (from `pip install rerun-sdk==0.36.3`), which the recording tests need; `.ci/run`
/// installs it. Panics with the install line when it is missing rather than skipping.
pub fn rerun_cli() -> Command {
    let ok = Command::new("rerun").arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
    assert!(ok, "the `rerun` CLI is needed: pip install \"rerun-sdk[datafusion]==0.36.3\" (see .ci/run)");
    Command::new("rerun")
}

/// `rerun rrd verify FILE` succeeds.
pub fn verify_rrd(path: &Path) {
    let out = rerun_cli().args(["rrd", "verify"]).arg(path).output().expect("rerun runs");
    assert!(
        out.status.success(),
        "rerun rrd verify {} failed:\n{}{}",
        path.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs a Python snippet with the Rerun reader; returns stdout.
pub fn python(script: &str) -> String {
    let out = Command::new("python3").arg("-c").arg(script).output().expect("python3 runs");
    assert!(
        out.status.success(),
        "python failed (the reader needs pip install \"rerun-sdk[datafusion]==0.36.3\"):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The texts of a recording's `/log` entity, read with the Rerun reader, joined by newlines.
pub fn read_log(path: &Path) -> String {
    let script = format!(
        r#"
import rerun.experimental as rrx
store = rrx.RrdReader({path:?}).stream().collect()
log = store.reader(index="step", contents="/log").to_pandas()
for c in log.columns:
    if "Text" in c or "text" in c:
        for v in log[c].dropna():
            print(v if isinstance(v, str) else "\n".join(str(x) for x in v))
"#,
        path = path.display().to_string()
    );
    python(&script)
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// What [`run_checked`] saw over a run.
#[derive(Debug, Default)]
pub struct RunChecks {
    pub steps: u64,
    pub solves: u64,
    pub unconverged: usize,
    pub largest_displacement_m: f64,
    pub failed: usize,
    /// Particles with any damage (stiffness factor below 1) at the end.
    pub damaged: usize,
}

/// Runs a scene to the end, asserting after every step the invariants of issue 5's hard-case
/// suite: no NaN or infinity anywhere; humidity within [h_b, h0]; total moisture never rising;
/// every equilibrium reaching its tolerance (residual force for CG, kinetic energy for dynamic
/// relaxation) or, where `allow_unconverged`, at least reported as a warning; intact
/// displacements below one particle spacing. `humidity_slack` is the excursion beyond
/// [h_b, h0] allowed, as a fraction of h0 − h_b (zero but for round-off where the operator is
/// monotone).
pub fn run_checked(
    config: SimulationConfig,
    label: &str,
    allow_unconverged: bool,
    humidity_slack: f64,
) -> (Simulation, RunChecks) {
    let mut sim = Simulation::new(config).unwrap_or_else(|e| panic!("{label}: {e}"));
    // The humidity stays between h0 and the environment's humidities (h_b under the seed's).
    let ((hb, h0), dx) = (sim.config().humidity_scale(), sim.config().dx_m);
    let (env_lo, env_hi) = sim.config().resolved_environment().range();
    let drying_only = env_lo == env_hi && env_hi <= sim.config().h0;
    let slack = 1e-9 + humidity_slack * (h0 - hb);
    let mut checks = RunChecks::default();
    let mut moisture = sim.metrics().total_moisture_m2;
    let mut stiffness: Vec<f64> = sim.mechanics().map(|m| m.stiffness().to_vec()).unwrap_or_default();
    let mut dissipated = 0.0f64;
    while let Some(report) = sim.step().unwrap_or_else(|e| panic!("{label}: {e}")) {
        let m = sim.metrics();
        assert!(sim.humidity_all().iter().all(|h| h.is_finite()), "{label}: humidity not finite at step {}", m.step);
        assert!(
            m.min_humidity >= hb - slack && m.max_humidity <= h0 + slack,
            "{label}: humidity [{}, {}] left [h_b, h0] at step {}",
            m.min_humidity,
            m.max_humidity,
            m.step
        );
        // Drying only takes moisture out; under wetting the change is what crossed the surface.
        let inflow = report.diffusion.and_then(|d| d.surface_inflow_m2);
        if drying_only {
            assert!(
                m.total_moisture_m2 <= moisture * (1.0 + 1e-12),
                "{label}: total moisture rose at step {}: {} → {}",
                m.step,
                moisture,
                m.total_moisture_m2
            );
        } else if let Some(inflow) = inflow {
            let gap = (m.total_moisture_m2 - moisture - inflow).abs();
            assert!(
                gap <= 1e-6 * inflow.abs() + 1e-12 * moisture,
                "{label}: moisture moved by {} at step {} but {inflow} crossed the surface",
                m.total_moisture_m2 - moisture,
                m.step
            );
        }
        moisture = m.total_moisture_m2;
        for e in &report.equilibria {
            assert!(e.relative_residual.is_finite() && e.kinetic_energy.is_finite(), "{label}: {e:?}");
            if !e.converged {
                checks.unconverged += 1;
                assert!(allow_unconverged, "{label}: equilibrium not reached at step {}: {e:?}", m.step);
            }
        }
        // Damage never decreases, and neither does the energy fracture has dissipated.
        if let Some(e) = m.dissipated_energy_j_per_m {
            assert!(
                e.is_finite() && e >= dissipated,
                "{label}: dissipated energy {dissipated} → {e} at step {}",
                m.step
            );
            dissipated = e;
        }
        if let Some(mech) = sim.mechanics() {
            for (k, (now, before)) in mech.stiffness().iter().zip(&stiffness).enumerate() {
                assert!(now <= before, "{label}: particle {k} healed at step {}: stiffness {before} → {now}", m.step);
            }
            stiffness.clear();
            stiffness.extend_from_slice(mech.stiffness());
            for (k, s) in mech.stress().iter().enumerate() {
                assert!(s.iter().all(|v| v.is_finite()), "{label}: stress of particle {k} not finite");
            }
            assert!(mech.stress_zz().iter().all(|v| v.is_finite()), "{label}: σ_zz not finite");
            // Generalised plane strain: the section's axial force and moments balanced.
            if let Some(imbalance) = mech.axial_imbalance() {
                let tolerance = sim.config().mechanics.tolerance;
                assert!(imbalance <= tolerance, "{label}: axial imbalance {imbalance} at step {}", m.step);
            }
            for (u, ok) in mech.displacement().iter().zip(mech.intact()) {
                assert!(u[0].is_finite() && u[1].is_finite(), "{label}: displacement not finite");
                if *ok {
                    checks.largest_displacement_m = checks.largest_displacement_m.max(u[0].hypot(u[1]));
                }
            }
        }
    }
    let reported = sim.warnings().iter().filter(|w| w.contains("not reached")).count();
    assert_eq!(reported, checks.unconverged, "{label}: every unconverged solve is reported: {:?}", sim.warnings());
    assert!(
        checks.largest_displacement_m < dx,
        "{label}: displacement {} m is not below dx",
        checks.largest_displacement_m
    );
    checks.steps = sim.step_count();
    checks.solves = sim.counts().mechanics_solves;
    checks.failed = sim.mechanics().map_or(0, |m| m.intact().iter().filter(|ok| !**ok).count());
    checks.damaged = sim.mechanics().map_or(0, |m| m.stiffness().iter().filter(|&&s| s < 1.0).count());
    println!(
        "{label}: {} steps, {} solves ({} unconverged), largest displacement {:.2} µm = {:.3} dx, {} failed, {} damaged",
        checks.steps,
        checks.solves,
        checks.unconverged,
        checks.largest_displacement_m * 1e6,
        checks.largest_displacement_m / dx,
        checks.failed,
        checks.damaged
    );
    (sim, checks)
}
