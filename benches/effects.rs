//! Effects cost only what they are (issue 5): the same scene (D1 at dx = 1.5 mm, 7 days) with
//! `["diffusion"]`, `["diffusion", "shrinkage"]` and all three effects, timed whole; before the
//! timings, one run of each prints its per-stage wall time and work counts, which show that a
//! stage runs only when its effect is named and that the mechanics is re-solved only when the
//! shrinkage strain moved by more than `mechanics.strain_tolerance`.
//! `cargo bench --bench effects`.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use workbench::config::{parse_set, Preset};
use workbench::solver::{Simulation, SimulationConfig};

const EFFECTS: [(&str, &str); 3] = [
    ("diffusion", "effects=[\"diffusion\"]"),
    ("diffusion+shrinkage", "effects=[\"diffusion\", \"shrinkage\"]"),
    ("all", "effects=[\"diffusion\", \"shrinkage\", \"cracking\"]"),
];

fn config(effects: &str) -> SimulationConfig {
    let sets = ["geometry.dx_mm=1.5", "drying.t_end_days=7", effects];
    let overrides: Vec<_> = sets.iter().map(|s| parse_set(s).unwrap()).collect();
    Preset::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/D1.toml"), &overrides).unwrap().to_config()
}

fn run(config: &SimulationConfig) -> Simulation {
    let mut sim = Simulation::new(config.clone()).unwrap();
    while sim.step().unwrap().is_some() {}
    sim
}

fn effects(c: &mut Criterion) {
    for (name, effects) in EFFECTS {
        let started = Instant::now();
        let sim = run(&config(effects));
        let (t, n) = (sim.timings(), sim.counts());
        eprintln!(
            "{name:<20} {:>6.2} s: setup {:.3}, diffusion {:.3}, mechanics {:.3}, failure {:.3}, cracks {:.3} s; \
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
    for (name, effects) in EFFECTS {
        let config = config(effects);
        group.bench_with_input(BenchmarkId::from_parameter(name), &config, |b, config| b.iter(|| run(config)));
    }
    group.finish();
}

criterion_group!(benches, effects);
criterion_main!(benches);
