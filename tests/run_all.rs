//! `workbench run-all`: each scheme to its own recording, summary and picture, and a table.

mod common;

#[test]
fn run_all_writes_every_scheme_and_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::workbench()
        .args(["run-all", "--only", "A1,D4", "--set", "geometry.dx_mm=3", "--set", "drying.t_end_days=2", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    for name in ["A1", "D4"] {
        common::verify_rrd(&dir.path().join(format!("{name}.rrd")));
        let summary = common::read_json(&dir.path().join(format!("{name}.json")));
        assert_eq!(summary["status"], "completed");
        assert_eq!(summary["preset"], name);
        assert!(dir.path().join(format!("{name}.png")).exists());
    }
    let table = std::fs::read_to_string(dir.path().join("run-all.md")).unwrap();
    // The table is in scheme order; the progress lines come as the runs finish (by default as
    // many run at a time as there are cores), so in either order.
    let (a1, d4) = (table.find("| A1 |").expect("A1 in the table"), table.find("| D4 |").expect("D4 in the table"));
    assert!(a1 < d4, "{table}");
    assert!(table.contains("| CG iterations | start to end (s) |"), "{table}");
    let progress: Vec<&str> = stderr.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(progress.len(), 2, "{stderr}");
    assert!(progress[0].starts_with("[ 1/2]") && progress[1].starts_with("[ 2/2]"), "{stderr}");
    assert!(progress.iter().any(|l| l.contains("] A1")) && progress.iter().any(|l| l.contains("] D4")), "{stderr}");
    // A second batch into the same folder is refused rather than replacing the runs.
    let again = common::workbench().args(["run-all", "--only", "A1", "--out"]).arg(dir.path()).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

#[test]
fn run_all_refuses_an_unknown_scheme_before_running_anything() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::workbench().args(["run-all", "--only", "A1,Z9", "--out"]).arg(dir.path()).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("Z9"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.path().join("A1.rrd").exists());
}

/// Schemes run side by side (sharing the cores, so each run's loops split across a varying
/// number of threads) give the same numbers as one after the other on all cores: the solver's
/// reductions do not depend on how the work is split.
#[test]
fn parallel_jobs_give_the_same_results() {
    let run = |jobs: &str| {
        let dir = tempfile::tempdir().unwrap();
        let out = common::workbench()
            .args(["run-all", "--only", "A1,C4", "--set", "geometry.dx_mm=2.5", "--set", "drying.t_end_days=3"])
            .args(["--jobs", jobs, "--out"])
            .arg(dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{stderr}");
        let steps =
            ["A1", "C4"].map(|name| common::read_json(&dir.path().join(format!("{name}.json")))["steps"].clone());
        (steps, stderr)
    };
    let (one, _) = run("1");
    let (two, stderr) = run("2");
    assert!(stderr.contains("2 at a time on "), "{stderr}");
    for (a, b) in one.iter().zip(&two) {
        assert!(a.as_array().is_some_and(|s| s.len() > 2), "{a}");
        assert_eq!(a, b, "the same scheme gave different steps with --jobs 2");
    }
    let damaged = one[1].as_array().unwrap().last().unwrap()["damaged_fraction"].as_f64().unwrap();
    assert!(damaged > 0.0, "C4 cracks within 3 days at this resolution, so the comparison covers failure rounds");
}

/// The seed's four families share their baseline (A3 = B2 = C2 = D2): run-all simulates such
/// schemes once and writes each its own recording, summary and picture under its own name,
/// with the numbers its own run would give.
#[test]
fn schemes_that_describe_the_same_run_are_simulated_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::workbench()
        .args(["run-all", "--only", "A3,A1,B2", "--set", "geometry.dx_mm=3", "--set", "drying.t_end_days=2", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("3 schemes, 2 runs"), "{stderr}");
    let table = std::fs::read_to_string(dir.path().join("run-all.md")).unwrap();
    assert!(table.contains("A3 = B2: the same scene, run once"), "{table}");
    let [a3, b2, a1] = ["A3", "B2", "A1"].map(|name| {
        common::verify_rrd(&dir.path().join(format!("{name}.rrd")));
        assert!(dir.path().join(format!("{name}.png")).exists());
        common::read_json(&dir.path().join(format!("{name}.json")))
    });
    assert_eq!((&a3["preset"], &b2["preset"]), (&"A3".into(), &"B2".into()));
    assert_ne!(a3["description"], b2["description"], "each summary carries its own scheme's description");
    assert_eq!(a3["steps"], b2["steps"]);
    // One simulation: the very same timings, to the nanosecond (two runs never match so).
    assert_eq!(a3["timing"], b2["timing"]);
    assert_ne!(a3["timing"], a1["timing"]);
    // And the numbers a run of B2 alone gives.
    let alone = tempfile::tempdir().unwrap();
    let out = common::workbench()
        .args(["run-all", "--only", "B2", "--set", "geometry.dx_mm=3", "--set", "drying.t_end_days=2", "--out"])
        .arg(alone.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(common::read_json(&alone.path().join("B2.json"))["steps"], b2["steps"]);
}
