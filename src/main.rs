//! `workbench`: run a preset to a Rerun recording (file and/or viewer), watch a preset and
//! re-run it on every edit, list presets and keys.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use workbench::commands::execute::{self, Outputs};
use workbench::commands::reproduce::{self, Physics, ReproduceRequest};
use workbench::commands::watch::{self, WatchRequest};
use workbench::commands::{run_all, study};
use workbench::config::{self, Preset};
use workbench::outputs::recording::{SinkSpec, DEFAULT_VIEWER_URL};
use workbench::outputs::RunStatus;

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
    /// Write the recording to this .rrd file (with --watch: a directory of numbered runs).
    #[arg(long, value_name = "FILE.rrd|DIR")]
    save: Option<PathBuf>,
    /// Stream to a running Rerun viewer (default: its standard local address).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_VIEWER_URL)]
    connect: Option<String>,
    /// Start a Rerun viewer (`rerun` on PATH) and stream to it.
    #[arg(long, conflicts_with = "connect")]
    spawn: bool,
    /// Send to the recording every N steps (overrides record.every).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    every: Option<u64>,
    /// Replace existing outputs (the old file stays until the new one is complete).
    #[arg(long)]
    force: bool,
    /// Write a JSON run summary (docs/model.md §15).
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Write every recorded step as CSV and VTK (.vtp + .pvd series) into this directory.
    #[arg(long, value_name = "DIR")]
    export: Option<PathBuf>,
    /// Write a picture of the final humidity and crack pattern.
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// Re-run whenever the preset file (or one it inherits from) is saved.
    #[arg(long)]
    watch: bool,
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
    /// Measure error against wall time over the numerical settings (docs/model.md §10), and the crack
    /// metrics of D1 against resolution and seed; writes study.csv, cracks.csv, study.md and
    /// study.png.
    Study {
        /// The small sweep (under 2 minutes) instead of the full one (under 30).
        #[arg(long)]
        quick: bool,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "recordings/study")]
        out: PathBuf,
        /// Resolutions (mm) of the crack part, e.g. --crack-dx 1,0.5,0.25.
        #[arg(long, value_name = "DX,...", value_delimiter = ',')]
        crack_dx: Option<Vec<f64>>,
        /// Seeds in the crack part: one count for every resolution, or one per resolution
        /// (--crack-dx 1,0.5,0.25 --seeds 3,3,1).
        #[arg(long, value_name = "N,...", value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..))]
        seeds: Option<Vec<u32>>,
        /// Fracture laws of the crack part (cracks.model), default strength,crack_band.
        #[arg(long, value_name = "MODEL,...", value_delimiter = ',')]
        crack_models: Option<Vec<String>>,
        /// Override a preset key in every run of the crack part (TOML value), e.g.
        /// --set cracks.max_tooth_drop=0.5; repeatable. The spacing, seed and law have their own
        /// options.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Run the crack part alone (writes cracks.csv and study.md only; refuses a folder that
        /// holds an earlier full study's study.csv or study.png).
        #[arg(long)]
        cracks_only: bool,
        #[command(flatten)]
        common: BatchArgs,
    },
    /// Run all 16 schemes (A1–D4): a recording, summary and picture each, and run-all.md.
    RunAll {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "recordings/all")]
        out: PathBuf,
        /// Only these schemes, e.g. --only A1,D4.
        #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
        only: Vec<String>,
        /// Override a preset key in every run (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Schemes run at the same time, all sharing the cores (default: as many as there are
        /// cores; 1: one after the other).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=64))]
        jobs: Option<u16>,
        #[command(flatten)]
        common: BatchArgs,
    },
    /// The 16 schemes over several random structures each: every run's metrics (runs.csv), the
    /// trends with their 95 % intervals and the seed's statements checked (report.md), and the
    /// seed's figures remade (docs/model.md §16). Started again with the same settings, it
    /// resumes where it stopped.
    Reproduce {
        /// Random structures (seeds 1..N) per scheme [default: 5; 2 with --quick].
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1000))]
        seeds: Option<u32>,
        /// Runs at the same time, all sharing the cores (default: one per core).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=64))]
        jobs: Option<u16>,
        /// Send every N-th step to the recordings (the first and last always) [default: 10].
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        every: Option<u64>,
        /// The small study for CI: dx = 2 mm, 2 seeds, A1, B1, C1, C4 and D1 (under a minute).
        #[arg(long)]
        quick: bool,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "recordings/reproduce")]
        out: PathBuf,
        /// Only these schemes, e.g. --only D1,D2,D3,D4.
        #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
        only: Vec<String>,
        /// Modelling choices to run the schemes under: defaults, strength (the seed's strength
        /// law), exchange (surface exchange instead of the held surface).
        #[arg(long, value_name = "NAME,...", value_delimiter = ',', default_value = "defaults")]
        physics: Vec<String>,
        /// Override a preset key in every run (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        common: BatchArgs,
    },
}

/// The options `study`, `run-all` and `reproduce` share.
#[derive(clap::Args, Debug)]
struct BatchArgs {
    /// Replace earlier outputs.
    #[arg(long)]
    force: bool,
    /// Directory of named presets.
    #[arg(long, value_name = "DIR")]
    presets_dir: Option<PathBuf>,
    /// No progress lines.
    #[arg(long, short)]
    quiet: bool,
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

/// Writes listing lines to stdout; a reader that stops early (`| head`) ends the listing
/// quietly instead of a panic.
fn print_lines(lines: impl IntoIterator<Item = String>) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    for line in lines {
        if writeln!(out, "{line}").is_err() {
            return;
        }
    }
}

fn list_presets(dir: &Path) -> Result<()> {
    print_lines(config::list(dir)?.into_iter().map(|(name, description)| format!("{name:<10} {description}")));
    Ok(())
}

/// The preset file and the overrides (`--set`, `--every`) of a run.
fn preset_request(args: &RunArgs) -> Result<(PathBuf, Vec<(String, toml::Value)>)> {
    let name = args.preset.as_deref().context("no preset given: use --preset NAME (see `workbench presets`)")?;
    let mut overrides = args.set.iter().map(|s| config::parse_set(s)).collect::<Result<Vec<_>, _>>()?;
    overrides.extend(execute::every_override(args.every));
    let path = config::locate(name, &presets_dir(args.presets_dir.clone()))?;
    Ok((path, overrides))
}

fn run_once(args: &RunArgs, stop: &AtomicBool) -> Result<RunStatus> {
    let (path, overrides) = preset_request(args)?;
    let preset = Preset::load(&path, &overrides)?;
    let outputs = Outputs {
        sinks: SinkSpec {
            save: args.save.clone(),
            force: args.force,
            connect: args.connect.clone(),
            spawn: args.spawn,
            name: None,
        },
        summary: args.summary.clone(),
        export: args.export.clone(),
        png: args.png.clone(),
        snapshots: None,
        force: args.force,
        quiet: args.quiet,
    };
    let outcome = execute::execute(&preset, &outputs, &|| stop.load(Ordering::SeqCst))?;
    Ok(outcome.status)
}

fn run_watch(args: &RunArgs, stop: Arc<AtomicBool>) -> Result<()> {
    if args.export.is_some() || args.png.is_some() || args.summary.is_some() {
        anyhow::bail!("--watch writes a recording and a summary per run into --save DIR; --export, --png and --summary work on single runs (drop --watch)");
    }
    if args.save.is_none() && args.connect.is_none() && !args.spawn {
        anyhow::bail!("--watch needs somewhere to send the runs: --connect (a running viewer), --spawn, or --save DIR");
    }
    if let Some(dir) = &args.save {
        if dir.extension().is_some_and(|e| e == "rrd") {
            anyhow::bail!("--watch --save {}: give a directory; each run writes <preset>-<n>.rrd there", dir.display());
        }
    }
    let (path, overrides) = preset_request(args)?;
    let request = WatchRequest {
        preset: path,
        overrides,
        save_dir: args.save.clone(),
        connect: args.connect.clone(),
        spawn: args.spawn,
        quiet: args.quiet,
    };
    watch::watch(&request, stop)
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
    // Run inside the thread pool: the sequential parts then execute on a pool thread instead of
    // competing for the two cores with idle workers spinning between parallel loops (measured:
    // a third of the CPU time went to the kernel's scheduler on small disks).
    let pool = rayon::ThreadPoolBuilder::new().build().expect("thread pool");
    let result = pool.install(|| match cli.command {
        Some(Command::Presets { presets_dir: dir }) => list_presets(&presets_dir(dir)).map(|_| RunStatus::Completed),
        Some(Command::Keys) => {
            print_lines(config::key_table().into_iter().map(|row| {
                format!("{:<38} {}\n{:<38} allowed: {}; default: {}", row.key, row.help, "", row.allowed, row.default)
            }));
            Ok(RunStatus::Completed)
        }
        Some(Command::Study {
            quick,
            out,
            crack_dx,
            seeds,
            crack_models,
            set,
            cracks_only,
            common: BatchArgs { force, presets_dir: dir, quiet },
        }) => {
            let options = study::StudyOptions {
                quick,
                presets_dir: presets_dir(dir),
                out_dir: out,
                force,
                crack_dx_mm: crack_dx,
                seeds,
                crack_models,
                crack_sets: set,
                cracks_only,
                quiet,
            };
            study::run(&options).map(|_| RunStatus::Completed)
        }
        Some(Command::RunAll { out, only, set, jobs, common: BatchArgs { force, presets_dir: dir, quiet } }) => {
            let overrides = set.iter().map(|s| config::parse_set(s)).collect::<Result<Vec<_>, _>>();
            overrides.map_err(anyhow::Error::from).and_then(|overrides| {
                let request = run_all::BatchRequest {
                    presets_dir: presets_dir(dir),
                    out_dir: out,
                    overrides,
                    only,
                    force,
                    quiet,
                    jobs: jobs.map(usize::from),
                };
                let results = run_all::run_all(&request, &|| stop.load(Ordering::SeqCst))?;
                let interrupted = results.iter().any(|(_, o)| o.status == RunStatus::Interrupted);
                Ok(if interrupted || stop.load(Ordering::SeqCst) {
                    RunStatus::Interrupted
                } else {
                    RunStatus::Completed
                })
            })
        }
        Some(Command::Reproduce {
            seeds,
            jobs,
            every,
            quick,
            out,
            only,
            physics,
            set,
            common: BatchArgs { force, presets_dir: dir, quiet },
        }) => physics.iter().map(|p| Physics::parse(p)).collect::<Result<Vec<_>>>().and_then(|physics| {
            // Check the sets here, so that a bad one is named before any run.
            for s in &set {
                config::parse_set(s)?;
            }
            let request = ReproduceRequest {
                presets_dir: presets_dir(dir),
                out_dir: out,
                seeds,
                jobs: jobs.map(usize::from),
                every,
                quick,
                only,
                physics,
                sets: set,
                force,
                quiet,
            };
            let result = reproduce::reproduce(&request, &|| stop.load(Ordering::SeqCst))?;
            Ok(if result.missing > 0 { RunStatus::Interrupted } else { RunStatus::Completed })
        }),
        None if cli.run.watch => run_watch(&cli.run, stop.clone()).map(|_| RunStatus::Completed),
        None => run_once(&cli.run, &stop),
    });
    match result {
        Ok(RunStatus::Interrupted) => ExitCode::from(130),
        Ok(RunStatus::Completed) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
