//! One frame in every output (issue 11): the stresses a user reads back from a recording (with
//! the Rerun reader) or from the CSV export (with Python's csv module), turned to radial and
//! hoop stress at the positions recorded beside them, match the exact plane-strain solution of
//! a homogeneous disk under radial drying (docs/model.md §10.3) at all angles.

mod common;

use std::path::Path;

use workbench::solver::verification::exact::{DiskDrying, RadialStress};
use workbench::solver::verification::{polar_stress, radial_drying_exact, stress_errors};
use workbench::solver::Simulation;

/// D2's diffusivity for 1.447 days: D t / R² = 0.02.
const SETS: [&str; 5] = [
    "aggregates.pa=0",
    "effects=[\"diffusion\",\"shrinkage\"]",
    "drying.t_end_days=1.447",
    "geometry.dx_mm=1",
    "record.every=1000",
];
const TAU: f64 = 4e-10 * 1.447 * 86_400.0 / (0.05 * 0.05);

/// RMS error beyond the two outer rows allowed, as a fraction of the exact surface hoop stress
/// (the solver's own is 0.7 % at dx = 1 mm with the exact humidity; the computed humidity and
/// the f32 columns add a little).
const RMS_TOLERANCE: f64 = 0.02;

fn args() -> Vec<String> {
    SETS.iter().flat_map(|s| ["--set".to_string(), s.to_string()]).collect()
}

/// The exact radial-drying stress of the scene's mortar disk at τ.
fn exact() -> RadialStress {
    let sim = Simulation::new(common::config("D2", &SETS)).unwrap();
    let c = sim.config();
    radial_drying_exact(&sim, &DiskDrying::new(c.h0, c.h_boundary, 1e-3), TAU)
}

/// Checks points (position in mm, stress in MPa) read from an output against the exact solution.
fn check(label: &str, points_mm_mpa: &[([f64; 2], [f64; 3])]) {
    let c = common::config("D2", &SETS);
    let points: Vec<([f64; 2], [f64; 3])> =
        points_mm_mpa.iter().map(|&([x, y], s)| ([x * 1e-3, y * 1e-3], s.map(|v| v * 1e6))).collect();
    assert_eq!(points.len(), 7845, "{label}: one point per particle");
    let exact = exact();
    let e = stress_errors(&points, c.radius_m, c.dx_m, &exact);
    println!(
        "{label}: RMS {:.3} %, profile {:.3} %, outer-row hoop {:+.2} %",
        e.rms * 100.0,
        e.profile * 100.0,
        e.surface_hoop * 100.0
    );
    assert!(e.rms < RMS_TOLERANCE, "{label}: RMS error {:.2} % of the surface hoop stress", e.rms * 100.0);
    // The particle nearest (25, 25) mm, on the diagonal where a flipped frame swaps σ_rr and
    // σ_θθ (and below the surface rows, whose staircase departs from the circle by up to 8 %).
    let (&([x, y], s), _) =
        points.iter().map(|p| (p, (p.0[0] - 0.025).hypot(p.0[1] - 0.025))).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let (sr, st) = polar_stress(s, x, y);
    let (er, et) = exact.stress(x.hypot(y));
    let scale = exact.stress(c.radius_m).1;
    println!(
        "{label}: at ({:.1}, {:.1}) mm σ_rr {:.3} MPa (exact {:.3}), σ_θθ {:.3} MPa (exact {:.3})",
        x * 1e3,
        y * 1e3,
        sr * 1e-6,
        er * 1e-6,
        st * 1e-6,
        et * 1e-6
    );
    assert!((st - et).abs() < 0.05 * scale && (sr - er).abs() < 0.05 * scale, "{label}: polar stress at the diagonal");
}

fn parse_points(json: &str) -> Vec<([f64; 2], [f64; 3])> {
    let rows: Vec<[f64; 5]> = serde_json::from_str(json).unwrap();
    rows.into_iter().map(|r| ([r[0], r[1]], [r[2], r[3], r[4]])).collect()
}

#[test]
fn recorded_and_exported_stresses_are_in_the_frame_of_their_positions() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("disk.rrd");
    let export = dir.path().join("export");
    let out = common::workbench()
        .args(["--preset", "D2", "--quiet", "--save"])
        .arg(&rrd)
        .arg("--export")
        .arg(&export)
        .args(args())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    // The recording, read with the Rerun reader: positions and stress columns of the last step.
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
names = ["/sim/particles:Points2D:positions"] + ["/sim/particles:stress_" + c for c in ("xx", "yy", "xy")]
t = store.reader(index="step", contents="/sim/particles").select("step", *[col(n) for n in names]).to_arrow_table()
columns = [t.column(i).to_pylist() for i in range(1, 5)]  # after the step column
last = {{}}
for k in range(1, 4):
    for v in columns[k]:
        if v is not None:
            last[k] = v
positions = next(v for v in columns[0] if v is not None)
print(json.dumps([[p[0], p[1], a, b, c] for p, a, b, c in zip(positions, last[1], last[2], last[3])]))
"#,
        path = rrd.display().to_string()
    );
    check("recording", &parse_points(&common::python(&script)));

    // The CSV export of the last step, read with Python's csv module.
    let last_csv = last_file(&export, "csv");
    let script = format!(
        r#"
import csv, json
rows = list(csv.DictReader(open({path:?})))
print(json.dumps([[float(r[k]) for k in ("x_mm", "y_mm", "stress_xx_mpa", "stress_yy_mpa", "stress_xy_mpa")] for r in rows]))
"#,
        path = last_csv.display().to_string()
    );
    check("csv", &parse_points(&common::python(&script)));
}

/// The export file of the highest step with extension `ext`.
fn last_file(dir: &Path, ext: &str) -> std::path::PathBuf {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files.pop().unwrap_or_else(|| panic!("no .{ext} in {}", dir.display()))
}
