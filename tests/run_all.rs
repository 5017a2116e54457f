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
    assert!(table.contains("| A1 |") && table.contains("| D4 |"), "{table}");
    assert!(stderr.contains("[ 1/2] A1") && stderr.contains("[ 2/2] D4"), "{stderr}");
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
