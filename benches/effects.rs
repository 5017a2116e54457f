//! Effects cost only what they are (issue 5): the same scene (D1 at dx = 1.5 mm, 7 days) with
//! `["diffusion"]`, `["diffusion", "shrinkage"]` and all three effects, timed whole, and the
//! same for the tidal preset (the splash zone, 48 steps a tide: the cost of a tide is the cost
//! of what it changes, issue 14), and all three with each of issue 15's additions — generalised
//! plane strain, creep (the Kelvin chain), ageing, and the three together; before the
//! timings, one run of each prints its per-stage wall time and work counts, which show that a
//! stage runs only when its effect is named and that the mechanics is re-solved only when the
//! shrinkage strain moved by more than `mechanics.strain_tolerance`.
//! `cargo bench --bench effects`.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use workbench::config::{parse_set, Preset};
use workbench::solver::{Simulation, SimulationConfig};

const GPS: &str = "mechanics.plane=\"generalized_plane_strain\"";

const EFFECTS: [(&str, &[&str]); 7] = [
    ("diffusion", &["effects=[\"diffusion\"]"]),
    ("diffusion+shrinkage", &["effects=[\"diffusion\", \"shrinkage\"]"]),
    ("all", &["effects=[\"diffusion\", \"shrinkage\", \"cracking\"]"]),
    ("all+axial", &["effects=[\"diffusion\", \"shrinkage\", \"cracking\"]", GPS]),
    ("all+creep", &["effects=[\"diffusion\", \"shrinkage\", \"cracking\", \"creep\"]"]),
    ("all+ageing", &["effects=[\"diffusion\", \"shrinkage\", \"cracking\", \"ageing\"]"]),
    ("all+axial+creep+ageing", &["effects=[\"diffusion\", \"shrinkage\", \"cracking\", \"creep\", \"ageing\"]", GPS]),
];

/// The scenes: D1 under the seed's held surface, and the splash zone's tides on D1's material.
const PRESETS: [&str; 2] = ["D1", "tidal"];

fn config(preset: &str, effects: &[&str]) -> SimulationConfig {
    let sets = ["geometry.dx_mm=1.5", "drying.t_end_days=7"].iter().chain(effects);
    let overrides: Vec<_> = sets.map(|s| parse_set(s).unwrap()).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("presets/{preset}.toml"));
    Preset::load(&path, &overrides).unwrap().to_config()
}

fn run(config: &SimulationConfig) -> Simulation {
    let mut sim = Simulation::new(config.clone()).unwrap();
    while sim.step().unwrap().is_some() {}
    sim
}

fn effects(c: &mut Criterion) {
    for (preset, (name, effects)) in PRESETS.iter().flat_map(|p| EFFECTS.iter().map(move |e| (p, e))) {
        let name = format!("{preset}/{name}");
        let started = Instant::now();
        let sim = run(&config(preset, effects));
        let (t, n) = (sim.timings(), sim.counts());
        eprintln!(
            "{name:<26} {:>6.2} s: setup {:.3}, diffusion {:.3}, mechanics {:.3}, failure {:.3}, cracks {:.3} s; \
             {} steps, {} equilibria ({} iterations), {} failure checks",
            started.elapsed().as_secs_f64(),
            t.setup.as_secs_f64(),
            t.diffusion.as_secs_f64(),
            t.mechanics.as_secs_f64(),
            t.failure.as_secs_f64(),
            t.cracks.as_secs_f64(),
            n.diffusion_steps,
            n.mechanics_solves,
            n.mechanics_iterations,
            n.failure_checks
        );
    }
    let mut group = c.benchmark_group("effects");
    group.sample_size(10).measurement_time(Duration::from_secs(8)).warm_up_time(Duration::from_secs(1));
    for (preset, (name, effects)) in PRESETS.iter().flat_map(|p| EFFECTS.iter().map(move |e| (p, e))) {
        let config = config(preset, effects);
        let id = BenchmarkId::from_parameter(format!("{preset}/{name}"));
        group.bench_with_input(id, &config, |b, config| b.iter(|| run(config)));
    }
    group.finish();
}

criterion_group!(benches, effects);
criterion_main!(benches);
