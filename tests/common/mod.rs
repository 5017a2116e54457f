//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use workbench::preset::{parse_set, Preset};
use workbench::solver::exact::DiskDrying;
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

pub fn config(name: &str, sets: &[&str]) -> SimulationConfig {
    preset(name, sets).to_config()
}

/// The 16 schemes of the seed's Table 2.
pub fn schemes() -> Vec<String> {
    ["A", "B", "C", "D"].iter().flat_map(|s| (1..=4).map(move |i| format!("{s}{i}"))).collect()
}

/// Relative L2 error of (h − h_b) against the exact disk solution at Fourier number τ.
pub fn relative_l2_error(sim: &Simulation, exact: &DiskDrying, tau: f64) -> f64 {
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
