//! Issue 4: `--watch` hot-reloads a preset. A temporary preset is run, edited mid-run (the run
//! stops and its recording is finished), edited again with a new α (a new numbered recording
//! with the new α in its `/log` and summary), broken (the error is printed, the process lives,
//! nothing is lost), fixed (a third run), deleted and recreated (still watched), and finally
//! stopped with Ctrl-C.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_secs(120);

/// A preset inheriting the shipped baseline, coarse so each run takes a second or two.
fn scene(alpha: &str, t_end_days: f64) -> String {
    let baseline = common::presets_dir().join("baseline.toml");
    format!(
        "inherits = {:?}\ndescription = \"watch test scene\"\n[geometry]\ndx_mm = 2.0\n\
         [drying]\nt_end_days = {t_end_days}\nalpha = {alpha}\n[numerics]\ndt_max_s = 21600.0\n[record]\nevery = 4\n",
        baseline.display().to_string()
    )
}

/// Writes like an editor that truncates and writes in pieces, so the debounce matters.
fn edit(path: &Path, text: &str) {
    let (a, b) = text.split_at(text.len() / 2);
    std::fs::write(path, a).unwrap();
    std::thread::sleep(Duration::from_millis(30));
    std::fs::write(path, format!("{a}{b}")).unwrap();
}

struct Session {
    child: Child,
    stderr: Arc<Mutex<String>>,
}

impl Session {
    fn start(preset: &Path, out: &Path) -> Session {
        let mut child = common::workbench()
            .args(["--watch", "--preset"])
            .arg(preset)
            .arg("--save")
            .arg(out)
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = stderr.clone();
        let pipe = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut s = sink.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        });
        Session { child, stderr }
    }

    fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Waits until `done` holds, failing with the session's stderr after [`TIMEOUT`].
    fn wait_for(&mut self, what: &str, done: impl Fn(&str) -> bool) {
        let started = Instant::now();
        loop {
            if done(&self.stderr()) {
                return;
            }
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("the watch session exited ({status}) while waiting for {what}:\n{}", self.stderr());
            }
            assert!(started.elapsed() < TIMEOUT, "timed out waiting for {what}:\n{}", self.stderr());
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = self.child.kill();
    }
}

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

fn alpha_of(summary: &Path) -> f64 {
    common::read_json(summary)["parameters"]["drying.alpha"].as_f64().expect("drying.alpha in the summary")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn watch_reruns_on_edits_survives_bad_ones_and_never_loses_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("scene.toml");
    let out = dir.path().join("runs");
    // Run 1 is long (a thousand days), so the first edit lands mid-run.
    std::fs::write(&preset, scene("2e-4", 1000.0)).unwrap();
    let mut s = Session::start(&preset, &out);
    let partial = workbench::outputs::atomic::partial_path(&out.join("scene-1.rrd"));
    s.wait_for("run 1 to start writing", |_| partial.exists());
    std::thread::sleep(Duration::from_millis(500));

    // Edit 1, mid-run: α changes; run 1 stops at a step boundary and run 2 follows.
    edit(&preset, &scene("5e-4", 3.0));
    let done2 = out.join("scene-2.json");
    s.wait_for("run 2 to finish", |_| done2.exists());
    let err = s.stderr();
    assert!(err.contains("run 1 stopped"), "{err}");
    let (rrd1, rrd2) = (out.join("scene-1.rrd"), out.join("scene-2.rrd"));
    common::verify_rrd(&rrd1);
    common::verify_rrd(&rrd2);
    let run1 = common::read_json(&out.join("scene-1.json"));
    assert_eq!(run1["status"], "interrupted");
    let run1_days = run1["steps"].as_array().unwrap().last().unwrap()["sim_time_s"].as_f64().unwrap() / 86400.0;
    assert!(run1_days < 1000.0, "run 1 was not stopped: it reached {run1_days} days");
    assert!(common::read_log(&rrd1).contains("interrupted"));
    assert_eq!(alpha_of(&out.join("scene-1.json")), 2e-4);
    assert_eq!(common::read_json(&out.join("scene-2.json"))["status"], "completed");
    assert_eq!(alpha_of(&out.join("scene-2.json")), 5e-4);
    let log2 = common::read_log(&rrd2);
    assert!(log2.contains("alpha = 0.0005"), "run 2's /log lacks the new α:\n{log2}");

    // Edit 2: malformed TOML. The error names the problem, the process lives, nothing new appears
    // and nothing old is touched.
    let before = files(&out);
    let sizes: Vec<u64> = before.iter().map(|p| p.metadata().unwrap().len()).collect();
    edit(&preset, "[drying\nalpha = 1e-4\n");
    s.wait_for("the parse error", |e| e.contains("error:"));
    std::thread::sleep(Duration::from_millis(1500));
    assert!(s.child.try_wait().unwrap().is_none(), "the session died on a bad edit:\n{}", s.stderr());
    assert!(s.stderr().contains("waiting for the next edit"), "{}", s.stderr());
    assert_eq!(files(&out), before, "a bad edit changed the output folder");
    let sizes_after: Vec<u64> = before.iter().map(|p| p.metadata().unwrap().len()).collect();
    assert_eq!(sizes, sizes_after);

    // Edit 3: an out-of-range value is also refused, naming the key and the range.
    edit(&preset, &scene("-1.0", 3.0));
    s.wait_for("the range error", |e| count(e, "error:") >= 2);
    let err = s.stderr();
    assert!(err.contains("drying.alpha"), "the range error does not name the key:\n{err}");
    assert_eq!(files(&out), before);

    // Edit 4: fixed. A third run, with its own α.
    edit(&preset, &scene("1e-4", 3.0));
    let done3 = out.join("scene-3.json");
    s.wait_for("run 3 to finish", |_| done3.exists());
    common::verify_rrd(&out.join("scene-3.rrd"));
    assert_eq!(alpha_of(&out.join("scene-3.json")), 1e-4);

    // Delete and recreate (as some editors save): the session waits, then runs again.
    std::fs::remove_file(&preset).unwrap();
    s.wait_for("the missing-file message", |e| e.contains("to return"));
    std::thread::sleep(Duration::from_millis(500));
    std::fs::write(&preset, scene("3e-4", 2.0)).unwrap();
    let done4 = out.join("scene-4.json");
    s.wait_for("run 4 to finish", |_| done4.exists());
    common::verify_rrd(&out.join("scene-4.rrd"));
    assert_eq!(alpha_of(&out.join("scene-4.json")), 3e-4);
    // Earlier runs are intact and no partial file is left behind.
    for k in 1..=3 {
        common::verify_rrd(&out.join(format!("scene-{k}.rrd")));
    }
    assert!(files(&out).iter().all(|p| !p.to_string_lossy().ends_with(".partial")), "{:?}", files(&out));

    // Ctrl-C ends the session cleanly.
    let kill = std::process::Command::new("kill").args(["-INT", &s.child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let started = Instant::now();
    let status = loop {
        if let Some(status) = s.child.try_wait().unwrap() {
            break status;
        }
        assert!(started.elapsed() < Duration::from_secs(10), "the session ignored Ctrl-C");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status}:\n{}", s.stderr());
}

#[test]
fn numbered_runs_never_reuse_an_existing_file() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["scene-1.rrd", "scene-2.json", "scene-7.rrd.partial", "other-9.rrd"] {
        std::fs::write(dir.path().join(name), b"x").unwrap();
    }
    assert_eq!(workbench::commands::watch::next_run_number(dir.path(), "scene"), 8);
    assert_eq!(workbench::commands::watch::next_run_number(dir.path(), "fresh"), 1);
}
