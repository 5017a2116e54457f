//! Issue 4 sinks: `--save` together with `--connect` streams to a running listener (the real
//! `rerun` from PATH, saving what it receives) and writes the file; with nothing listening the
//! run still finishes, warns, and the file verifies.

mod common;

use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

const SMALL: [&str; 6] = ["--set", "geometry.dx_mm=2", "--set", "drying.t_end_days=3", "--set", "record.every=4"];

/// A TCP port nobody listens on right now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn wait_until_listening(port: u16) {
    let started = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(started.elapsed() < Duration::from_secs(60), "the rerun listener did not open port {port}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// What a recording holds, read with the Rerun reader: the recorded steps, the humidity of
/// each, and the mean-humidity series.
fn contents(path: &Path) -> serde_json::Value {
    let script = format!(
        r#"
import json
import rerun.experimental as rrx
from datafusion import col
store = rrx.RrdReader({path:?}).stream().collect()
t = store.reader(index="step", contents="/sim/particles").select("step", col("/sim/particles:humidity")).to_arrow_table()
rows = [(s, h) for s, h in zip(t.column(0).to_pylist(), t.column(1).to_pylist()) if h is not None]
m = store.reader(index="step", contents="/stats/mean_humidity").to_pandas()
series = [c for c in m.columns if "Scalars" in c or "scalars" in c]
means = [float(v[0]) for v in m[series[0]].dropna()]
print(json.dumps({{"steps": [r[0] for r in rows], "humidity": [r[1] for r in rows], "means": means}}))
"#,
        path = path.display().to_string()
    );
    serde_json::from_str(&common::python(&script)).unwrap()
}

/// A small D1 run saved to `saved` and streamed to a viewer on `port`.
fn save_and_connect(saved: &Path, port: u16) -> std::process::Output {
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    common::workbench()
        .args(["--preset", "D1", "--quiet", "--save"])
        .arg(saved)
        .args(["--connect", &url])
        .args(SMALL)
        .output()
        .unwrap()
}

#[test]
fn save_and_connect_both_receive_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let received = dir.path().join("received.rrd");
    // The real viewer binary, headless: it saves whatever the SDK streams to it.
    // In its own process group: `rerun` from pip is a Python launcher of the native viewer,
    // and the signal must reach both.
    let mut listener = common::rerun_cli()
        .args(["--port", &port.to_string(), "--save"])
        .arg(&received)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let group = format!("-{}", listener.id());
    wait_until_listening(port);
    let saved = dir.path().join("saved.rrd");
    let out = save_and_connect(&saved, port);
    // Let the listener write out what it got, then stop it as a user would.
    std::thread::sleep(Duration::from_millis(1500));
    std::process::Command::new("kill").args(["-INT", "--", &group]).status().unwrap();
    let started = Instant::now();
    while listener.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(20) {
            std::process::Command::new("kill").args(["-KILL", "--", &group]).status().ok();
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    // The native viewer may outlive its launcher by a moment: give the group a few seconds,
    // then kill what is left. (No assertion on `kill -0`: an exited child reparented to a
    // container's PID 1 may stay a zombie, which `kill -0` still finds.)
    std::thread::sleep(Duration::from_secs(2));
    std::process::Command::new("kill").args(["-KILL", "--", &group]).status().ok();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("warning"), "a listening viewer produced a warning:\n{stderr}");
    common::verify_rrd(&saved);
    // Both sinks hold the same data. (`rerun rrd compare` is no use here: the two streams batch
    // rows into chunks differently and each blueprint has its own ids.)
    let (file, streamed) = (contents(&saved), contents(&received));
    let steps = file["steps"].as_array().unwrap();
    assert!(steps.len() >= 2, "{steps:?}");
    assert_eq!(streamed["steps"], file["steps"]);
    assert_eq!(streamed["humidity"], file["humidity"], "the viewer received other humidity values than the file holds");
    assert!(file["means"].as_array().unwrap().len() >= steps.len());
    assert_eq!(streamed["means"], file["means"]);
}

#[test]
fn no_viewer_listening_is_a_warning_and_the_file_is_complete() {
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("alone.rrd");
    let out = save_and_connect(&saved, free_port());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("warning: no viewer is listening"), "{stderr}");
    common::verify_rrd(&saved);
    assert!(contents(&saved)["steps"].as_array().unwrap().len() >= 2);
}

#[test]
fn a_malformed_viewer_url_is_an_error_naming_the_flag() {
    let out =
        common::workbench().args(["--preset", "D1", "--quiet", "--connect", "not a url"]).args(SMALL).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("--connect") && stderr.contains("rerun+http://"), "{stderr}");
}

#[test]
fn spawn_without_rerun_on_path_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::workbench()
        .args(["--preset", "D1", "--quiet", "--spawn"])
        .args(SMALL)
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("rerun") && stderr.contains("PATH") && stderr.contains("pip install"), "{stderr}");
}
