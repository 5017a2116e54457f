//! `workbench`: run a preset to a Rerun recording, list presets.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use workbench::preset::{self, Preset};
use workbench::progress::ProgressObserver;
use workbench::recording::{RerunObserver, SinkSpec};
use workbench::run::{self, Observer, RunOutcome, RunStatus};
use workbench::summary::SummaryObserver;

#[derive(Parser, Debug)]
#[command(
    name = "workbench",
    version,
    about = "SPH simulator of drying-shrinkage cracking in a concrete pile cross-section"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Args, Debug, Default)]
struct RunArgs {
    /// Preset name (in the presets directory) or path to a .toml file.
    #[arg(long)]
    preset: Option<String>,
    /// Write the recording to this .rrd file.
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
    /// Replace an existing recording or summary (the old file stays until the new one is complete).
    #[arg(long)]
    force: bool,
    /// Write a JSON run summary (SPEC §15).
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Override a preset key for this run, e.g. --set aggregates.pa=0.2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Directory of named presets.
    #[arg(long, value_name = "DIR")]
    presets_dir: Option<PathBuf>,
    /// No progress bar and no closing report.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the presets with their descriptions.
    Presets {
        #[arg(long, value_name = "DIR")]
        presets_dir: Option<PathBuf>,
    },
    /// List every preset key with its allowed values, default and meaning.
    Keys,
}

/// `presets/` in the working directory, else the one shipped beside the sources.
fn presets_dir(given: Option<PathBuf>) -> PathBuf {
    given.unwrap_or_else(|| {
        let local = PathBuf::from("presets");
        if local.is_dir() {
            local
        } else {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("presets")
        }
    })
}

fn list_presets(dir: &Path) -> Result<()> {
    for (name, description) in preset::list(dir)? {
        println!("{name:<10} {description}");
    }
    Ok(())
}

fn load_preset(args: &RunArgs) -> Result<Preset> {
    let name = args.preset.as_deref().context("no preset given: use --preset NAME (see `workbench presets`)")?;
    let overrides = args.set.iter().map(|s| preset::parse_set(s)).collect::<Result<Vec<_>, _>>()?;
    let path = preset::locate(name, &presets_dir(args.presets_dir.clone()))?;
    Ok(Preset::load(&path, &overrides)?)
}

fn report(outcome: &RunOutcome) {
    let t = &outcome.timing;
    eprintln!(
        "{} steps, {:.2} days simulated, mean humidity {:.4}",
        outcome.steps,
        outcome.sim_time_s / 86_400.0,
        outcome.final_metrics.mean_humidity
    );
    eprintln!(
        "wall time {:.2} s: setup {:.2}, diffusion {:.2} ({} CG iterations), mechanics {:.2}, failure {:.2}, cracks {:.2}, recording {:.2}",
        t.total.as_secs_f64(),
        t.setup.as_secs_f64(),
        t.diffusion.as_secs_f64(),
        outcome.counts.cg_iterations,
        t.mechanics.as_secs_f64(),
        t.failure.as_secs_f64(),
        t.cracks.as_secs_f64(),
        t.recording.as_secs_f64()
    );
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
}

fn run_once(args: &RunArgs, stop: &AtomicBool) -> Result<RunOutcome> {
    let preset = load_preset(args)?;
    if let Some(path) = &args.summary {
        if path.exists() && !args.force {
            anyhow::bail!("--summary {}: the file exists; pass --force to replace it", path.display());
        }
    }
    let mut observers: Vec<Box<dyn Observer>> = Vec::new();
    if args.save.is_some() {
        observers.push(Box::new(RerunObserver::new(SinkSpec { save: args.save.clone(), force: args.force })?));
    }
    if let Some(path) = &args.summary {
        observers.push(Box::new(SummaryObserver::new(path.clone())));
    }
    observers.push(Box::new(ProgressObserver::new(args.quiet)));
    if args.save.is_none() && args.summary.is_none() && !args.quiet {
        eprintln!("note: neither --save nor --summary given; the run writes nothing");
    }
    let outcome = run::run(&preset, &mut observers, stop)?;
    if !args.quiet {
        report(&outcome);
        if let Some(path) = &args.save {
            eprintln!("recording: {}", path.display());
        }
    }
    Ok(outcome)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // First Ctrl-C: stop at the next step boundary and finish the files. Second: leave now.
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: finishing the current step and closing the recording (Ctrl-C again to abort)");
        });
    }
    let result = match cli.command {
        Some(Command::Presets { presets_dir: dir }) => list_presets(&presets_dir(dir)).map(|_| None),
        Some(Command::Keys) => {
            for (key, allowed, default, help) in preset::key_table() {
                println!("{key:<38} {help}\n{:<38} allowed: {allowed}; default: {default}", "");
            }
            Ok(None)
        }
        None => run_once(&cli.run, &stop).map(Some),
    };
    match result {
        Ok(Some(outcome)) if outcome.status == RunStatus::Interrupted => ExitCode::from(130),
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
