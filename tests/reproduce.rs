//! `workbench reproduce` (docs/model.md §16): its report says what its runs' own summaries say,
//! its intervals hold their means, the C family's humidity does not depend on α, a stopped study
//! resumes to the report of an unbroken one, and the D family is one drying history seen at four
//! ages under a held surface.

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use workbench::commands::reproduce::figures::read_png;
use workbench::commands::reproduce::records::Metric;
use workbench::commands::reproduce::report::{cell, Study, SCHEME_METRICS, SURFACE_METRICS};
use workbench::commands::reproduce::{
    self, finished, Physics, ReproduceRequest, RunId, CSV_FILE, QUICK_SCHEMES, REPORT_FILE,
};
use workbench::outputs::atomic::partial_path;
use workbench::solver::Simulation;

fn quick(out: &Path) -> ReproduceRequest {
    ReproduceRequest {
        presets_dir: common::presets_dir(),
        out_dir: out.to_path_buf(),
        seeds: None,
        jobs: None,
        every: None,
        quick: true,
        only: Vec::new(),
        physics: vec![Physics::Defaults],
        sets: Vec::new(),
        force: false,
        quiet: true,
    }
}

/// The CSV's rows as (header → cell) maps.
fn read_csv(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

#[test]
fn the_quick_study_reports_its_runs_and_resumes_to_the_same_report() {
    let whole = tempfile::tempdir().unwrap();
    let result = reproduce::reproduce(&quick(whole.path()), &|| false).unwrap();
    let runs = QUICK_SCHEMES.len() * 2;
    assert_eq!((result.ran, result.kept, result.missing, result.records.len()), (runs, 0, 0, runs));

    // Every CSV row equals its run's own summary, read here without the workbench's reader.
    let rows = read_csv(&whole.path().join(CSV_FILE));
    assert_eq!(rows.len(), runs);
    for row in &rows {
        let summary = common::read_json(
            &whole.path().join(&row["physics"]).join(format!("{}-seed{}.json", row["scheme"], row["seed"])),
        );
        assert_eq!(summary["status"], "completed");
        assert_eq!(summary["parameters"]["seed"].as_u64().unwrap().to_string(), row["seed"]);
        let last = summary["steps"].as_array().unwrap().last().unwrap();
        for key in
            ["crack_length_mm", "damaged_fraction", "dominant_cracks", "mean_humidity", "dissipated_energy_j_per_m"]
        {
            let from_csv: f64 = row[key].parse().unwrap();
            assert_eq!(from_csv, last[key].as_f64().unwrap(), "{} seed {} {key}", row["scheme"], row["seed"]);
        }
        let shape = &summary["crack_shape"];
        let surface = shape["surface_cracks"].as_f64().unwrap();
        assert!(surface >= 1.0, "{row:?}");
        let spacing: f64 = row["surface_crack_spacing_mm"].parse().unwrap();
        assert!((spacing - std::f64::consts::PI * 100.0 / surface).abs() < 1e-9);
    }

    // The report's statistics are those of the CSV's values; every interval holds its mean; the
    // report prints them.
    let report = std::fs::read_to_string(&result.report).unwrap();
    let study = Study::of(&result.plan, &result.records);
    for s in &study.schemes {
        for metric in Metric::ALL {
            let values: Vec<f64> = rows
                .iter()
                .filter(|r| r["scheme"] == s.scheme)
                .filter_map(|r| r[metric.name()].parse::<f64>().ok())
                .collect();
            let Some(stat) = s.stat(metric) else {
                assert!(values.is_empty(), "{} {}", s.scheme, metric.name());
                continue;
            };
            assert_eq!(stat.n, values.len());
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            assert!((stat.mean - mean).abs() <= 1e-12 * mean.abs().max(1.0), "{} {}", s.scheme, metric.name());
            if let Some((lo, hi)) = stat.bounds {
                assert!(lo <= stat.mean && stat.mean <= hi, "{} {}: {stat:?}", s.scheme, metric.name());
            }
            if SCHEME_METRICS.contains(&metric) || SURFACE_METRICS.contains(&metric) {
                assert!(report.contains(&cell(Some(stat), metric)), "{} {} not in the report", s.scheme, metric.name());
            }
        }
    }

    // The C family's humidity is the same whatever α: the mean and the field's non-uniformity at
    // each seed, and the humidity tiles pixel for pixel.
    for seed in 1..=2u64 {
        let at = |scheme: &str| rows.iter().find(|r| r["scheme"] == scheme && r["seed"] == seed.to_string()).unwrap();
        for key in ["mean_humidity", "humidity_nonuniformity"] {
            assert_eq!(at("C1")[key], at("C4")[key], "seed {seed} {key}");
        }
        assert_ne!(at("C1")["crack_length_mm"], at("C4")["crack_length_mm"]);
        let tile = |scheme: &str| {
            let run = RunId { physics: Physics::Defaults, scheme: scheme.into(), seed };
            read_png(&run.snapshots(whole.path()).humidity_png()).unwrap()
        };
        assert_eq!(tile("C1"), tile("C4"), "seed {seed}");
    }
    assert!(report.contains("| C: the humidity is the same whatever α |"), "{report}");
    assert!(report.contains("**reproduces**: largest difference across the family at one seed 0.0e0"), "{report}");

    // The figures decode, with a row per scheme (humidity) and the 4 × 4 crack panel.
    let figures = whole.path().join("figures");
    let (w, h, _) = read_png(&figures.join("humidity_C.png")).unwrap();
    assert!(w > 4 * reproduce::TILE_PX && h > 2 * reproduce::TILE_PX, "{w} × {h}");
    let (w, h, _) = read_png(&figures.join("cracks.png")).unwrap();
    assert!(w > 4 * reproduce::TILE_PX && h > 4 * reproduce::TILE_PX, "{w} × {h}");
    assert!(read_png(&figures.join("trends.png")).is_ok());
    common::verify_rrd(&whole.path().join("defaults").join("D1-seed1.rrd"));

    // Stopped after the third finished run (the runs in progress are interrupted at their next
    // step), then started again: it re-runs only what did not finish and writes the same files.
    let broken = tempfile::tempdir().unwrap();
    let stopped = AtomicBool::new(false);
    let plan_runs = result.plan.runs();
    let stop = || {
        if !stopped.load(Ordering::SeqCst) && plan_runs.iter().filter(|r| finished(r, broken.path())).count() >= 3 {
            stopped.store(true, Ordering::SeqCst);
        }
        stopped.load(Ordering::SeqCst)
    };
    let first = reproduce::reproduce(&quick(broken.path()), &stop).unwrap();
    assert!(
        first.missing > 0 && first.records.len() >= 3,
        "{} finished, {} missing",
        first.records.len(),
        first.missing
    );
    let partial = std::fs::read_to_string(&first.report).unwrap();
    assert!(partial.contains(&format!("**{} runs of the plan have not finished**", first.missing)), "{partial}");
    let second = reproduce::reproduce(&quick(broken.path()), &|| false).unwrap();
    assert_eq!(second.kept, first.records.len());
    assert_eq!(second.ran + second.kept, runs);
    assert_eq!(second.missing, 0);
    for file in [CSV_FILE, REPORT_FILE, "figures/cracks.png", "figures/trends.png", "figures/humidity_A.png"] {
        let (a, b) =
            (std::fs::read(whole.path().join(file)).unwrap(), std::fs::read(broken.path().join(file)).unwrap());
        assert!(a == b, "{file} differs between the unbroken and the resumed study");
    }
    // A finished study started again runs nothing.
    let third = reproduce::reproduce(&quick(broken.path()), &|| false).unwrap();
    assert_eq!((third.ran, third.kept), (0, runs));
    // Each invocation's cost is kept: the three of them made every run once.
    let timing = common::read_json(&broken.path().join(reproduce::TIMING_FILE));
    let sessions = timing.as_array().unwrap();
    assert_eq!(sessions.len(), 3);
    let made: u64 = sessions.iter().map(|s| s["runs_made"].as_u64().unwrap()).sum();
    assert_eq!(made as usize, runs);
}

#[test]
fn a_study_keeps_its_runs_for_more_seeds_and_refuses_other_settings() {
    let dir = tempfile::tempdir().unwrap();
    let mut request = quick(dir.path());
    request.only = vec!["C1".into()];
    request.seeds = Some(1);
    let first = reproduce::reproduce(&request, &|| false).unwrap();
    assert_eq!((first.ran, first.kept), (1, 0));
    // One more seed: the first run is kept. A crash had left the new run's partial recording
    // and the study's lock of a process that is gone: both are taken over.
    request.seeds = Some(2);
    let run2 = RunId { physics: Physics::Defaults, scheme: "C1".into(), seed: 2 };
    let partial = partial_path(&run2.recording(dir.path()));
    std::fs::write(&partial, b"cut short").unwrap();
    std::fs::write(dir.path().join(reproduce::LOCK_FILE), u32::MAX.to_string()).unwrap();
    let second = reproduce::reproduce(&request, &|| false).unwrap();
    assert_eq!((second.ran, second.kept, second.records.len()), (1, 1, 2));
    assert!(!partial.exists() && !dir.path().join(reproduce::LOCK_FILE).exists());
    common::verify_rrd(&run2.recording(dir.path()));
    // A study running in the folder (this process, as seen from another) is not disturbed.
    std::fs::write(dir.path().join(reproduce::LOCK_FILE), "1").unwrap();
    let e = reproduce::reproduce(&request, &|| false).unwrap_err().to_string();
    assert!(e.contains("another reproduce (process 1)"), "{e}");
    std::fs::remove_file(dir.path().join(reproduce::LOCK_FILE)).unwrap();
    // Another model under the same names is refused.
    request.sets = vec!["drying.alpha=3e-4".into()];
    let e = reproduce::reproduce(&request, &|| false).unwrap_err().to_string();
    assert!(e.contains("other settings") && e.contains("--force"), "{e}");
    request.seeds = Some(0);
    let e = reproduce::reproduce(&request, &|| false).unwrap_err().to_string();
    assert!(e.contains("--seeds 0"), "{e}");
    let e = Physics::parse("wet").unwrap_err().to_string();
    assert!(e.contains("defaults, strength, exchange"), "{e}");
    // A bad --set names its key before any run.
    let out = common::workbench()
        .args(["reproduce", "--quick", "--set", "drying.alpha=-1", "--out"])
        .arg(dir.path().join("other"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("drying.alpha"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Under a held surface and a constant diffusivity the humidity depends on D·t only, and the
/// quasi-static mechanics on the humidity's history only: D1 (Dh = 2·10⁻¹⁰) at 28 days is the
/// baseline D2 (4·10⁻¹⁰) at 14 days, when D2's time steps are half of D1's.
#[test]
fn the_d_family_is_the_baseline_at_rescaled_times() {
    let base = ["geometry.dx_mm=2"];
    let d1 = common::config("D1", &base);
    let halved = [
        "geometry.dx_mm=2",
        "drying.t_end_days=14",
        &format!("numerics.dt_initial_s={}", d1.time.dt_initial_s / 2.0),
        &format!("numerics.dt_max_s={}", d1.time.dt_max_s / 2.0),
    ];
    let d2 = common::config("D2", &halved);
    assert_eq!(d2.dh_m2_per_s, 2.0 * d1.dh_m2_per_s);
    let finish = |config| {
        let mut sim = Simulation::new(config).unwrap();
        let mut steps = 0;
        while sim.step().unwrap().is_some() {
            steps += 1;
        }
        (steps, sim)
    };
    let ((steps1, mut slow), (steps2, mut fast)) = (finish(d1), finish(d2));
    assert_eq!(steps1, steps2);
    assert!((slow.time_s() - 2.0 * fast.time_s()).abs() < 1e-6 * slow.time_s());
    let worst = slow.humidity().iter().zip(fast.humidity()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "humidity differs by {worst:.2e}");
    let (da, db) = (slow.damage().unwrap(), fast.damage().unwrap());
    let damage = da.iter().zip(&db).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(damage < 1e-5, "damage differs by {damage:.2e}");
    assert!(da.iter().filter(|&&d| d > 0.0).count() > 50, "the check needs a cracked disk");
    let (ma, mb) = (slow.metrics(), fast.metrics());
    assert_eq!(ma.crack_count, mb.crack_count);
    assert_eq!(ma.dominant_cracks, mb.dominant_cracks);
}

/// The baseline under two family names (A3 = B2) is one simulation per seed, and each name
/// keeps its own files and row, with that simulation's numbers (its varied parameter is its own).
#[test]
fn runs_of_the_same_scene_share_one_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let mut request = quick(dir.path());
    request.only = vec!["A3".into(), "B2".into(), "C1".into()];
    let result = reproduce::reproduce(&request, &|| false).unwrap();
    assert_eq!((result.ran, result.simulated, result.records.len()), (6, 4, 6));
    let rows = read_csv(&dir.path().join(CSV_FILE));
    for seed in ["1", "2"] {
        let row = |scheme: &str| rows.iter().find(|r| r["scheme"] == scheme && r["seed"] == seed).unwrap().clone();
        let (a3, b2) = (row("A3"), row("B2"));
        for (key, value) in &a3 {
            if key != "scheme" && key != "parameter" {
                assert_eq!(value, &b2[key], "seed {seed}: {key} of A3 and B2");
            }
        }
        assert!(finished(
            &RunId { physics: Physics::Defaults, scheme: "B2".into(), seed: seed.parse().unwrap() },
            dir.path()
        ));
    }
    let timing = common::read_json(&dir.path().join(reproduce::TIMING_FILE));
    assert_eq!(timing[0]["simulations"], 4);
}
