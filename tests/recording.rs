//! docs/model.md §14–15: a recording written by the binary, read back by the real Rerun reader.

mod common;

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use workbench::solver::Simulation;

const SMALL: [&str; 8] = [
    "--set",
    "geometry.dx_mm=2",
    "--set",
    "drying.t_end_days=3",
    "--set",
    "record.every=4",
    "--set",
    "effects=[\"diffusion\"]",
];

fn save(preset: &str, path: &Path, extra: &[&str]) -> std::process::Output {
    common::workbench()
        .args(["--preset", preset, "--quiet", "--save"])
        .arg(path)
        .args(SMALL)
        .args(extra)
        .output()
        .unwrap()
}

/// Python reading a `/stats` scalar series of a collected `store` as (sim_time in s, value)
/// pairs, with Rerun's reader.
const SERIES_PY: &str = r#"
def series(path):
    df = store.reader(index="sim_time", contents=path).to_pandas()
    t = [c for c in df.columns if "sim_time" in c][0]
    v = [c for c in df.columns if "Scalars" in c][0]
    out = []
    for ti, vi in zip(df[t], df[v]):
        if vi is None:
            continue
        vals = list(vi) if hasattr(vi, "__len__") else [vi]
        out.append((ti.total_seconds() if hasattr(ti, "total_seconds") else float(ti), float(vals[0])))
    return out
"#;

/// Saves a run of `preset` with exactly the `--set` values `sets` (not `SMALL`'s).
fn save_with(preset: &str, path: &Path, sets: &[&str]) -> std::process::Output {
    common::workbench()
        .args(["--preset", preset, "--quiet", "--save"])
        .arg(path)
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .output()
        .unwrap()
}

/// Reads `/sim/particles:humidity` of every recorded step: returns (step, values) pairs.
fn read_humidity(path: &Path) -> Vec<(i64, Vec<f64>)> {
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
t = store.reader(index="step", contents="/sim/particles").select("step", col("/sim/particles:humidity")).to_arrow_table()
rows = [(s, h) for s, h in zip(t.column(0).to_pylist(), t.column(1).to_pylist()) if h is not None]
print(json.dumps(rows))
"#,
        path = path.display().to_string()
    );
    serde_json::from_str(&common::python(&script)).unwrap()
}

#[test]
fn recording_verifies_and_holds_the_solver_humidity() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("D1.rrd");
    let out = save("D1", &rrd, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);

    // The same scene in-process: the recorded columns must be its values (as f32).
    let config = common::config("D1", &["geometry.dx_mm=2", "drying.t_end_days=3", "effects=[\"diffusion\"]"]);
    let mut sim = Simulation::new(config).unwrap();
    let mut expected = vec![(0i64, sim.humidity().to_vec())];
    while sim.step().unwrap().is_some() {
        if sim.step_count().is_multiple_of(4) || sim.is_finished() {
            expected.push((sim.step_count() as i64, sim.humidity().to_vec()));
        }
    }
    let recorded = read_humidity(&rrd);
    assert_eq!(recorded.iter().map(|r| r.0).collect::<Vec<_>>(), expected.iter().map(|e| e.0).collect::<Vec<_>>());
    for ((step, got), (_, want)) in recorded.iter().zip(&expected) {
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-6, "step {step}: recorded humidity differs by {worst}");
    }
    // Humidity actually moved: the first and last recorded fields differ.
    assert!(recorded.first().unwrap().1 != recorded.last().unwrap().1);
}

#[test]
fn recording_has_the_contracted_entities_timelines_and_log() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("A2.rrd");
    assert!(save("A2", &rrd, &[]).status.success());
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
store = rrx.RrdReader({path:?}).stream().collect()
schema = store.schema()
cols = [str(c).split("\n")[0] for c in schema]
stats = store.reader(index="sim_time", contents="/stats/**").to_pandas()
log = store.reader(index="step", contents="/log").to_pandas()
texts = [str(v) for c in log.columns if "Text" in c or "text" in c for v in log[c].dropna()]
print(json.dumps({{"paths": schema.entity_paths(), "cols": cols, "stats_rows": len(stats), "log": texts}}))
"#,
        path = rrd.display().to_string()
    );
    let v: serde_json::Value = serde_json::from_str(&common::python(&script)).unwrap();
    let paths: Vec<String> = serde_json::from_value(v["paths"].clone()).unwrap();
    for p in ["/sim/particles", "/sim/aggregates", "/sim/phase_map", "/stats/mean_humidity", "/log"] {
        assert!(paths.iter().any(|x| x == p), "missing {p} in {paths:?}");
    }
    // Each column by its exact name: entity path and component (or the timeline's index).
    let cols: Vec<String> = serde_json::from_value(v["cols"].clone()).unwrap();
    for c in [
        "Index(timeline:step)",
        "Index(timeline:sim_time)",
        "Column name: /sim/particles:humidity",
        "Column name: /sim/particles:phase",
        "Column name: /sim/particles:Points2D:positions",
        "Column name: /stats/mean_humidity:Scalars:scalars",
        "Column name: /log:TextLog:text",
    ] {
        assert!(cols.iter().any(|x| x == c), "missing column `{c}` in {cols:?}");
    }
    assert!(v["stats_rows"].as_u64().unwrap() >= 2);
    let log = v["log"].to_string();
    assert!(log.contains("parameters of preset A2") && log.contains("pa = 0.2"), "{log}");
    assert!(log.contains("run completed"), "{log}");
}

#[test]
fn an_existing_recording_is_not_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("keep.rrd");
    std::fs::write(&rrd, b"precious").unwrap();
    let out = save("D1", &rrd, &[]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(std::fs::read(&rrd).unwrap(), b"precious");
    let out = save("D1", &rrd, &["--force"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);
}

#[test]
fn ctrl_c_leaves_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("long.rrd");
    // A long explicit run, so the signal lands mid-run.
    let child = common::workbench()
        .args(["--preset", "D4", "--quiet", "--save"])
        .arg(&rrd)
        .args(["--set", "numerics.integrator=explicit_euler", "--set", "geometry.dx_mm=1", "--set", "record.every=200"])
        .args(["--set", "effects=[\"diffusion\"]"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let partial = workbench::outputs::atomic::partial_path(&rrd);
    let started = Instant::now();
    while !partial.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "run never started");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(700));
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(rrd.exists() && !partial.exists());
    common::verify_rrd(&rrd);
    let steps = read_humidity(&rrd);
    assert!(!steps.is_empty());
}

#[test]
fn summary_has_the_specified_fields() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let out =
        common::workbench().args(["--preset", "B1", "--quiet", "--summary"]).arg(&json).args(SMALL).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["preset"], "B1");
    assert_eq!(v["effects"], serde_json::json!(["diffusion"]));
    assert_eq!(v["parameters"]["aggregates.d_max_mm"], 10.0);
    assert_eq!(v["parameters"]["geometry.dx_mm"], 2.0);
    let p = &v["particles"];
    assert_eq!(
        p["total"].as_u64().unwrap(),
        p["mortar"].as_u64().unwrap() + p["itz"].as_u64().unwrap() + p["aggregate"].as_u64().unwrap()
    );
    assert!((v["aggregates"]["area_fraction"].as_f64().unwrap() - 0.3).abs() < 0.005);
    assert!(v["aggregates"]["particle_fraction"].as_f64().is_some());
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() >= 2);
    let last = steps.last().unwrap();
    assert!((last["sim_time_s"].as_f64().unwrap() - 3.0 * 86_400.0).abs() < 1e-6);
    assert!(last["mean_humidity"].as_f64().unwrap() < steps[0]["mean_humidity"].as_f64().unwrap());
    // Humidity-only: no mechanics metrics, no mechanics time.
    assert!(last.get("crack_count").is_none() && last.get("max_principal_stress_mpa").is_none());
    for k in ["setup", "diffusion", "mechanics", "failure", "cracks", "recording", "total"] {
        assert!(v["timing"][k].as_f64().is_some(), "timing.{k}");
    }
    assert_eq!(v["timing"]["mechanics"], 0.0);
    assert!(v["timing"]["diffusion"].as_f64().unwrap() > 0.0);
}

/// With all effects: the stress and damage columns, /sim/damage, /sim/cracks and the crack
/// series (docs/model.md §14), and the damage column equals the solver's.
#[test]
fn cracking_recording_has_damage_cracks_and_stress() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("C4.rrd");
    let sets = ["geometry.dx_mm=2", "drying.t_end_days=3", "record.every=4"];
    let out = save_with("C4", &rrd, &sets);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
schema = store.schema()
t = store.reader(index="step", contents="/sim/particles").select("step", col("/sim/particles:damage"), col("/sim/particles:stress_xx"), col("/sim/particles:max_principal_stress"), col("/sim/particles:crack_opening_um"), col("/sim/particles:dissipated_energy_j_per_m2")).to_arrow_table()
rows = [r for r in zip(*[t.column(i).to_pylist() for i in range(6)]) if r[1] is not None]
# An opening cracked through is infinite, which JSON lacks: null.
rows[-1] = list(rows[-1][:4]) + [[w if w == w and abs(w) != float("inf") else None for w in rows[-1][4]], rows[-1][5]]
c = store.reader(index="step", contents="/sim/cracks").select("step", col("/sim/cracks:LineStrips2D:strips")).to_arrow_table()
strips = [r for r in zip(*[c.column(i).to_pylist() for i in range(2)]) if r[1] is not None][-1]
print(json.dumps({{"paths": schema.entity_paths(), "last": rows[-1], "strips": strips}}))
"#,
        path = rrd.display().to_string()
    );
    let v: serde_json::Value = serde_json::from_str(&common::python(&script)).unwrap();
    let paths: Vec<String> = serde_json::from_value(v["paths"].clone()).unwrap();
    for p in [
        "/sim/damage",
        "/sim/cracks",
        "/stats/failed_fraction",
        "/stats/crack_count",
        "/stats/crack_length_mm",
        "/stats/crack_spanning_tree_mm",
        "/stats/damaged_fraction",
        "/stats/cracked_fraction",
        "/stats/dissipated_energy_j_per_m",
        "/stats/crack_width_mean_um",
        "/stats/crack_width_max_um",
        "/stats/radial_surface_share",
        "/stats/lattice_axis_share",
        "/stats/dominant_cracks",
        "/stats/max_principal_stress_mpa",
    ] {
        assert!(paths.iter().any(|x| x == p), "missing {p} in {paths:?}");
    }
    // No scatter drawn, so no map of it (the ring's test has one).
    assert!(!paths.iter().any(|x| x == "/sim/strength_map"), "{paths:?}");
    let last = v["last"].as_array().unwrap();
    let damage: Vec<f64> = serde_json::from_value(last[1].clone()).unwrap();
    let principal: Vec<f64> = serde_json::from_value(last[3].clone()).unwrap();

    let mut sim = Simulation::new(common::config("C4", &sets)).unwrap();
    while sim.step().unwrap().is_some() {}
    let expected = sim.damage().unwrap();
    assert_eq!(last[0].as_i64().unwrap() as u64, sim.step_count());
    assert_eq!(damage.len(), expected.len());
    assert!(damage.iter().zip(&expected).all(|(a, b)| (a - *b as f64).abs() < 1e-9), "damage differs");
    assert!(expected.iter().any(|&d| d > 0.5), "C4 should crack within 3 days");
    let solver = sim.mechanics().unwrap().max_principal_stress();
    let worst = principal.iter().zip(&solver).map(|(a, b)| (a - b * 1e-6).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "max principal stress differs by {worst} MPa");
    // The crack band's opening (µm; docs/model.md §7.8), float32 in the file, infinite (null
    // here) exactly where the solver's is.
    let opening: Vec<Option<f64>> = serde_json::from_value(last[4].clone()).unwrap();
    let solver = sim.crack_openings_m().unwrap();
    assert_eq!(opening.len(), solver.len());
    for (i, (got, want)) in opening.iter().zip(&solver).enumerate() {
        match got {
            None => assert!(want.is_infinite(), "particle {i}: recorded through, solver {want} m"),
            Some(w) => {
                assert!((w - want * 1e6).abs() <= 1e-6 * (want * 1e6).max(1.0), "particle {i}: {w} µm, {want} m")
            }
        }
    }
    assert!(solver.iter().any(|&w| w > 0.0), "C4 should open a crack within 3 days");
    // The dissipated energy per unit crack area (J/m², docs/model.md §7.1) times each cell's
    // width dx sums to the scene's dissipated energy per metre.
    let energy: Vec<f64> = serde_json::from_value(last[5].clone()).unwrap();
    let total: f64 = energy.iter().sum::<f64>() * sim.particles().dx;
    let expected = sim.dissipated_energy_j_per_m().unwrap();
    assert!(expected > 0.0 && (total / expected - 1.0).abs() < 1e-5, "recorded {total} J/m, solver {expected} J/m");

    // `/sim/cracks` is the cracks' skeleton (docs/model.md §14): links between lattice
    // neighbours (a side, dx, or a corner, √2 dx), as long together as the skeleton of every
    // crack the analysis found, read back by the Rerun reader.
    let strips: Vec<Vec<[f64; 2]>> = serde_json::from_value(v["strips"][1].clone()).unwrap();
    assert_eq!(v["strips"][0].as_i64().unwrap() as u64, sim.step_count());
    let dx_mm = sim.particles().dx * 1e3;
    let mut recorded = 0.0;
    for strip in &strips {
        assert_eq!(strip.len(), 2);
        let length = ((strip[1][0] - strip[0][0]).powi(2) + (strip[1][1] - strip[0][1]).powi(2)).sqrt();
        let side = (length - dx_mm).abs() < 1e-4 || (length - 2f64.sqrt() * dx_mm).abs() < 1e-4;
        assert!(side, "a crack link {length} mm long at dx = {dx_mm} mm");
        recorded += length;
    }
    let skeleton_mm: f64 = sim.cracks().unwrap().cracks.iter().map(|c| c.skeleton_m * 1e3).sum();
    println!("{} crack links, {recorded:.3} mm; skeleton {skeleton_mm:.3} mm", strips.len());
    assert!(
        !strips.is_empty() && (recorded - skeleton_mm).abs() < 1e-3 * strips.len() as f64,
        "{recorded} against {skeleton_mm}"
    );
}

/// issue 14: a tidal run records `/stats/environment_humidity`, and read back with Rerun's own
/// reader it is the square wave at the recorded times (1 while wet, 0.75 while dry, the value
/// after any switch at that moment), beside a mean humidity that stays between the two.
#[test]
fn a_tidal_recording_carries_the_environments_humidity() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("tidal.rrd");
    // Every step recorded, so that both halves of each tide are sampled.
    let out = save("tidal", &rrd, &["--set", "record.every=1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
store = rrx.RrdReader({path:?}).stream().collect()
{SERIES_PY}
print(json.dumps({{"env": series("/stats/environment_humidity"), "mean": series("/stats/mean_humidity")}}))
"#,
        path = rrd.display().to_string()
    );
    let v: serde_json::Value = serde_json::from_str(&common::python(&script)).unwrap();
    let env: Vec<(f64, f64)> = serde_json::from_value(v["env"].clone()).unwrap();
    let mean: Vec<(f64, f64)> = serde_json::from_value(v["mean"].clone()).unwrap();
    let period = 12.42 * 3600.0;
    assert!(env.len() > 100, "{} environment samples", env.len());
    let (mut wet, mut dry) = (0, 0);
    for (t, h) in &env {
        let phase = (t / period).fract();
        // Away from the switches (where the recorded time rounds), wet on the first half.
        if (phase - 0.5).abs() < 1e-6 || !(1e-6..=1.0 - 1e-6).contains(&phase) {
            continue;
        }
        let want = if phase < 0.5 { 1.0 } else { 0.75 };
        assert!((h - want).abs() < 1e-6, "t = {t} s (phase {phase:.3}): recorded {h}, the tide says {want}");
        if want == 1.0 {
            wet += 1;
        } else {
            dry += 1;
        }
    }
    assert!(wet > 20 && dry > 20, "{wet} wet and {dry} dry samples");
    assert!(mean.iter().all(|(_, h)| *h >= 0.75 - 1e-9 && *h <= 1.0 + 1e-9), "mean humidity left [0.75, 1]");
}

/// issue 15: the long pile's recording (`presets/pile.toml`), read back with Rerun's own reader:
/// the age factors are Model Code 2010's at the recorded times (E(t)/E₂₈ = β_cc^0.5, f_t(t)/f_t,28
/// = β_cc, β_cc = exp(0.25 (1 − √(28/t))), t = 7 days + the recorded time), and the recorded
/// `stress_zz` of the last step balances the section (Σ σ_zz against Σ |σ_zz|, float32).
#[test]
fn a_long_pile_recording_carries_its_age_and_its_axial_stress() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("pile.rrd");
    // Coarse and short, with the preset's own effects (not `SMALL`'s humidity alone).
    let out = save_with("pile", &rrd, &["geometry.dx_mm=2", "drying.t_end_days=3", "record.every=4"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
{SERIES_PY}
t = store.reader(index="step", contents="/sim/particles").select("step", col("/sim/particles:stress_zz")).to_arrow_table()
zz = [r for r in zip(*[t.column(i).to_pylist() for i in range(2)]) if r[1] is not None][-1][1]
print(json.dumps({{"youngs": series("/stats/ageing/youngs_factor"), "strength": series("/stats/ageing/strength_factor"),
                   "modulus": series("/stats/modulus_factor"), "zz": zz}}))
"#,
        path = rrd.display().to_string()
    );
    let v: serde_json::Value = serde_json::from_str(&common::python(&script)).unwrap();
    let youngs: Vec<(f64, f64)> = serde_json::from_value(v["youngs"].clone()).unwrap();
    let strength: Vec<(f64, f64)> = serde_json::from_value(v["strength"].clone()).unwrap();
    let modulus: Vec<(f64, f64)> = serde_json::from_value(v["modulus"].clone()).unwrap();
    assert!(youngs.len() > 5 && youngs.len() == strength.len() && !modulus.is_empty(), "{v}");
    for ((t, e), (_, f)) in youngs.iter().zip(&strength) {
        let age = 7.0 + t / 86_400.0;
        let beta = (0.25 * (1.0 - (28.0 / age).sqrt())).exp();
        // Stored as f64 scalars; the recorded time is in whole nanoseconds.
        assert!((e - beta.sqrt()).abs() < 1e-9 && (f - beta).abs() < 1e-9, "t = {t} s: {e}, {f} against β = {beta}");
    }
    // Creep makes the modulus the steps solve with softer than the aged one.
    let (_, last_modulus) = modulus[modulus.len() - 1];
    let (_, last_youngs) = youngs[youngs.len() - 1];
    assert!(last_modulus < last_youngs, "{last_modulus} against {last_youngs}");
    let zz: Vec<f64> = serde_json::from_value(v["zz"].clone()).unwrap();
    let (sum, abs) = zz.iter().fold((0.0, 0.0), |(s, a), x| (s + x, a + x.abs()));
    assert!(abs > 0.0 && sum.abs() < 1e-4 * abs, "axial force {sum} against Σ|σ_zz| {abs}");
}

/// docs/model.md §7.7 and §14–15: the ring's flaws, read back from its recording with Rerun's
/// reader and from its CSV export: a static `tensile_strength` column (MPa) that is NaN in the
/// steel core and, in the mortar, the drawn field (mean the mortar's strength, scatter c = 0.1,
/// neighbours 1 mm apart alike, particles 4ℓ apart unrelated), the solver's values, and a
/// `/sim/strength_map` whose weakest and strongest particles take the ends of viridis.
#[test]
fn a_ring_recording_and_export_carry_its_flaws() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("ring.rrd");
    let export = dir.path().join("export");
    let sets = ["geometry.dx_mm=1", "drying.t_end_days=0.25", "record.every=1000"];
    let out = common::workbench()
        .args(["--preset", "ring", "--quiet", "--save"])
        .arg(&rrd)
        .arg("--export")
        .arg(&export)
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    common::verify_rrd(&rrd);
    let script = format!(
        r#"
import json, math
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
t = store.reader(index="step", contents="/sim/**").select(
    col("/sim/particles:tensile_strength"), col("/sim/particles:phase"),
    col("/sim/particles:Points2D:positions"), col("/sim/strength_map:Points2D:colors")).to_arrow_table()
row = [t.column(k).to_pylist()[0] for k in range(4)]
strength = [None if math.isnan(s) else s for s in row[0]]
print(json.dumps({{"paths": store.schema().entity_paths(), "strength": strength, "phase": row[1],
                   "xy": row[2], "colors": row[3]}}))
"#,
        path = rrd.display().to_string()
    );
    let v: serde_json::Value = serde_json::from_str(&common::python(&script)).unwrap();
    let paths: Vec<String> = serde_json::from_value(v["paths"].clone()).unwrap();
    assert!(paths.iter().any(|p| p == "/sim/strength_map"), "{paths:?}");
    let strength: Vec<Option<f64>> = serde_json::from_value(v["strength"].clone()).unwrap();
    let phase: Vec<u8> = serde_json::from_value(v["phase"].clone()).unwrap();
    let xy: Vec<[f64; 2]> = serde_json::from_value(v["xy"].clone()).unwrap();
    let colors: Vec<u32> = serde_json::from_value(v["colors"].clone()).unwrap();
    assert!(strength.len() == phase.len() && xy.len() == phase.len() && colors.len() == phase.len());

    let config = common::config("ring", &sets);
    let mortar_mpa = config.materials.mortar.tensile_strength_pa.unwrap() * 1e-6;
    // Only the steel core (the aggregate's slot) never fails; the ring has no ITZ.
    for (s, &ph) in strength.iter().zip(&phase) {
        assert_eq!(s.is_none(), ph == 2, "phase {ph} with strength {s:?}");
    }
    let mortar: Vec<([f64; 2], f64)> =
        xy.iter().zip(&strength).filter_map(|(p, s)| s.map(|s| (*p, s / mortar_mpa - 1.0))).collect();
    let n = mortar.len() as f64;
    let mean = mortar.iter().map(|m| m.1).sum::<f64>() / n;
    let var = mortar.iter().map(|m| (m.1 - mean).powi(2)).sum::<f64>() / n;
    // The annulus holds about (π (50² − 30²) mm²) / (2π ℓ²) = 32 independent patches of
    // ℓ = 5 mm: the mean strays by about c/√32 = 0.018 and the scatter by about c/√64 = 0.013;
    // the bounds are three of those.
    println!("mortar {n}: mean factor {:.4}, scatter {:.4}", 1.0 + mean, var.sqrt());
    assert!(mean.abs() < 0.054, "mean strength factor {}", 1.0 + mean);
    assert!((var.sqrt() - 0.1).abs() < 0.04, "scatter {}", var.sqrt());
    // The correlation of the recorded field at three distances, against exp(−r²/2ℓ²).
    let correlation = |lo: f64, hi: f64| {
        let (mut sum, mut pairs) = (0.0, 0usize);
        for (i, a) in mortar.iter().enumerate() {
            for b in &mortar[i + 1..] {
                let r = ((a.0[0] - b.0[0]).powi(2) + (a.0[1] - b.0[1]).powi(2)).sqrt();
                if (lo..hi).contains(&r) {
                    sum += (a.1 - mean) * (b.1 - mean);
                    pairs += 1;
                }
            }
        }
        sum / pairs as f64 / var
    };
    let (near, at_l, far) = (correlation(0.95, 1.05), correlation(4.5, 5.5), correlation(20.0, 25.0));
    println!("correlation at 1 mm {near:.3} (exact 0.980), at ℓ {at_l:.3} (0.607), at 4–5ℓ {far:.3} (0)");
    assert!(near > 0.9, "neighbours 1 mm apart correlate {near}");
    assert!((at_l - (-0.5f64).exp()).abs() < 0.15, "at ℓ: {at_l}");
    assert!(far.abs() < 0.2, "4ℓ apart: {far}");

    // The map's colours: the weakest particle dark purple, the strongest yellow (viridis).
    let breakable: Vec<(usize, f64)> = strength.iter().enumerate().filter_map(|(i, s)| s.map(|s| (i, s))).collect();
    let weakest = breakable.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    let strongest = breakable.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    assert_eq!(colors[weakest], 0x440154ff, "weakest colour {:08x}", colors[weakest]);
    assert_eq!(colors[strongest], 0xfde725ff, "strongest colour {:08x}", colors[strongest]);

    // The solver's values, and the CSV export's.
    let sim = Simulation::new(config).unwrap();
    let solver = sim.intact_strength_pa().unwrap();
    let csv_path = std::fs::read_dir(&export)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap();
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = text.lines();
    let k = lines.next().unwrap().split(',').position(|h| h == "tensile_strength_mpa").expect("CSV column");
    let csv: Vec<f64> = lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect();
    assert_eq!(csv.len(), solver.len());
    for ((s, c), r) in solver.iter().zip(&csv).zip(&strength) {
        match (s, r) {
            (Some(s), Some(r)) => assert!((s * 1e-6 - c).abs() < 1e-12 && (s * 1e-6 - r).abs() < 1e-6 * c),
            (None, None) => assert!(c.is_nan()),
            _ => panic!("solver {s:?}, recording {r:?}"),
        }
    }
}
