//! `--watch`: run a preset, then re-run it whenever its file (or a preset it inherits from)
//! is saved, each run a new recording — named after the preset and a run number, so a viewer
//! shows the runs side by side, and with `--save DIR` a new numbered file that never replaces
//! an earlier one.
//!
//! The watcher follows the directories holding the files, so an editor's delete-and-recreate
//! or rename-over save is still seen, and a preset that disappears is waited for. Editors write
//! in several events: a change counts once no event has arrived for [`DEBOUNCE`]. An edit that
//! arrives mid-run stops the run at the next step boundary (its recording is finished, marked
//! interrupted) and starts the next. A bad edit prints its error (and logs it to the viewer)
//! and the watcher waits for the next one; earlier recordings stay as they are.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use notify::{RecursiveMode, Watcher};
use toml::Value;

use super::execute::{self, Outputs};
use crate::config::Preset;
use crate::outputs::recording::{self, SinkSpec};
use crate::outputs::RunStatus;

/// Quiet time after the last file event before an edit counts.
pub const DEBOUNCE: Duration = Duration::from_millis(400);

/// What a watch session runs and where its runs go.
#[derive(Clone, Debug)]
pub struct WatchRequest {
    pub preset: PathBuf,
    pub overrides: Vec<(String, Value)>,
    /// Numbered recordings (and summaries) go here.
    pub save_dir: Option<PathBuf>,
    /// A viewer to stream every run to.
    pub connect: Option<String>,
    pub spawn: bool,
    pub quiet: bool,
}

/// Shared between the file watcher's thread and the session.
#[derive(Default)]
struct Edits {
    /// Files whose changes count (canonical where possible).
    interest: Mutex<BTreeSet<PathBuf>>,
    pending: AtomicBool,
    last: Mutex<Option<Instant>>,
}

impl Edits {
    fn concerns(&self, path: &Path) -> bool {
        let interest = self.interest.lock().expect("not poisoned");
        interest.iter().any(|f| same_file_name(f, path))
    }
}

/// Same directory and file name (the file itself may not exist right now).
fn same_file_name(a: &Path, b: &Path) -> bool {
    a.file_name() == b.file_name() && canonical_dir(a) == canonical_dir(b)
}

fn canonical_dir(p: &Path) -> Option<PathBuf> {
    let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    dir.canonicalize().ok()
}

/// The next unused run number for `stem` in `dir` (1 for the first): never one whose
/// recording, partial recording or summary exists.
pub fn next_run_number(dir: &Path, stem: &str) -> u32 {
    let mut n = 0;
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(rest) = name.strip_prefix(&format!("{stem}-")) {
                let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
                if let Ok(k) = digits.parse::<u32>() {
                    n = n.max(k);
                }
            }
        }
    }
    n + 1
}

/// Runs the watch session until `stop` is set (Ctrl-C).
pub fn watch(request: &WatchRequest, stop: Arc<AtomicBool>) -> Result<()> {
    if let Some(dir) = &request.save_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--save {}: cannot create the directory", dir.display()))?;
    }
    let stem = request.preset.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "preset".into());
    let viewer = if request.spawn { Some(recording::spawn_viewer()?) } else { request.connect.clone() };
    let edits = Arc::new(Edits::default());
    edits.interest.lock().expect("not poisoned").insert(absolute(&request.preset));
    let handler_edits = edits.clone();
    let mut watcher = notify::recommended_watcher(move |event: notify::Result<notify::Event>| {
        if let Ok(event) = event {
            // Reading a preset (as every run does) is an access event, not an edit: counting it
            // would restart the session for ever.
            if matches!(event.kind, notify::EventKind::Access(_)) {
                return;
            }
            if event.paths.iter().any(|p| handler_edits.concerns(p)) {
                *handler_edits.last.lock().expect("not poisoned") = Some(Instant::now());
                handler_edits.pending.store(true, Ordering::SeqCst);
            }
        }
    })
    .context("cannot start the file watcher")?;
    let mut watched_dirs: BTreeSet<PathBuf> = BTreeSet::new();
    let mut watch_dirs_of = |files: &[PathBuf], watcher: &mut notify::RecommendedWatcher| -> Result<()> {
        for f in files {
            if let Some(dir) = canonical_dir(f) {
                if watched_dirs.insert(dir.clone()) {
                    watcher
                        .watch(&dir, RecursiveMode::NonRecursive)
                        .with_context(|| format!("cannot watch {}", dir.display()))?;
                }
            }
        }
        Ok(())
    };
    watch_dirs_of(std::slice::from_ref(&request.preset), &mut watcher)?;

    let say = |text: &str| {
        if !request.quiet {
            eprintln!("{text}");
        }
    };
    let mut errors = 0;
    loop {
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        edits.pending.store(false, Ordering::SeqCst);
        match Preset::load(&request.preset, &request.overrides) {
            Err(e) => {
                eprintln!("error: {e}");
                if !request.preset.exists() {
                    eprintln!("waiting for {} to return", request.preset.display());
                } else {
                    eprintln!("waiting for the next edit of {}", request.preset.display());
                }
                errors += 1;
                if let Some(url) = &viewer {
                    log_error_to_viewer(url, &format!("{stem}-error{errors}"), &e.to_string());
                }
            }
            Ok(preset) => {
                {
                    let mut interest = edits.interest.lock().expect("not poisoned");
                    for f in &preset.files {
                        interest.insert(absolute(f));
                    }
                }
                watch_dirs_of(&preset.files, &mut watcher)?;
                let k = request.save_dir.as_deref().map_or(1, |d| next_run_number(d, &stem));
                let outputs = Outputs {
                    sinks: SinkSpec {
                        save: request.save_dir.as_ref().map(|d| d.join(format!("{stem}-{k}.rrd"))),
                        force: false,
                        connect: viewer.clone(),
                        spawn: false,
                        name: Some(format!("{stem}-run{k}")),
                    },
                    summary: request.save_dir.as_ref().map(|d| d.join(format!("{stem}-{k}.json"))),
                    quiet: request.quiet,
                    ..Default::default()
                };
                say(&format!("run {k} of {}", request.preset.display()));
                let should_stop = || stop.load(Ordering::SeqCst) || edits.pending.load(Ordering::SeqCst);
                match execute::execute(&preset, &outputs, &should_stop) {
                    Ok(outcome) => {
                        if edits.pending.load(Ordering::SeqCst) && outcome.status == RunStatus::Interrupted {
                            say(&format!("run {k} stopped: {} changed", request.preset.display()));
                        }
                    }
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        if let Some(url) = &viewer {
                            errors += 1;
                            log_error_to_viewer(url, &format!("{stem}-error{errors}"), &format!("{e:#}"));
                        }
                    }
                }
            }
        }
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        say(&format!("watching {} (Ctrl-C to stop)", request.preset.display()));
        // Wait for an edit, then for the editor to finish writing.
        loop {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            let last = *edits.last.lock().expect("not poisoned");
            if edits.pending.load(Ordering::SeqCst) && last.is_some_and(|t| t.elapsed() >= DEBOUNCE) {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn absolute(p: &Path) -> PathBuf {
    let dir = canonical_dir(p).unwrap_or_else(|| PathBuf::from("."));
    dir.join(p.file_name().unwrap_or_default())
}

/// Sends an error to the viewer as its own short recording; a viewer that is not there is
/// not an error.
fn log_error_to_viewer(url: &str, name: &str, text: &str) {
    let Ok(uri) = url.parse() else { return };
    let Ok(rec) = rerun::RecordingStreamBuilder::new(recording::APPLICATION_ID).recording_name(name).buffered() else {
        return;
    };
    rec.set_sinks((rerun::sink::GrpcSink::new(uri),));
    // As for the runs: the name is a recording property, or the viewer lists `<unknown>`.
    rec.send_recording_name(name).ok();
    rec.log("/log", &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::ERROR)).ok();
    rec.flush_with_timeout(Duration::from_secs(2)).ok();
}
