//! Speed of the humidity stage (issue 2): µs per particle-step of each explicit operator at
//! 31,417 particles, on 1 and 2 threads, and the wall time of a whole 28-day humidity-only D1
//! run with the default (implicit) integrator. `cargo bench --bench diffusion`.

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use workbench::config::{parse_set, Preset};
use workbench::solver::Simulation;

/// D1 with humidity only (the preset also names shrinkage and cracking, whose mechanics this
/// bench does not measure), and `sets` on top.
fn config(sets: &[&str]) -> workbench::solver::SimulationConfig {
    let humidity_only = ["effects=[\"diffusion\"]"];
    let overrides: Vec<_> = humidity_only.iter().chain(sets).map(|s| parse_set(s).unwrap()).collect();
    Preset::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/D1.toml"), &overrides).unwrap().to_config()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn explicit_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("explicit_step");
    group.measurement_time(Duration::from_secs(4));
    for (operator, boundary) in [("single_pass", "ghost_wall"), ("two_step", "ghost_ring")] {
        let op = format!("numerics.diffusion_operator={operator}");
        let bd = format!("numerics.boundary={boundary}");
        let mut sim =
            Simulation::new(config(&["numerics.integrator=explicit_euler", "drying.t_end_days=36500", &op, &bd]))
                .unwrap();
        group.throughput(Throughput::Elements(sim.particles().n_real as u64));
        for threads in [1, 2] {
            let p = pool(threads);
            group.bench_with_input(BenchmarkId::new(operator, format!("{threads}_threads")), &threads, |b, _| {
                p.install(|| b.iter(|| sim.step().unwrap()))
            });
        }
    }
    group.finish();
}

fn whole_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("whole_run");
    group.sample_size(10).measurement_time(Duration::from_secs(30));
    group.bench_function("D1_humidity_28_days_default_implicit", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(config(&[])).unwrap();
            while sim.step().unwrap().is_some() {}
            sim.mean_humidity()
        })
    });
    group.finish();
}

criterion_group!(benches, explicit_step, whole_run);
criterion_main!(benches);
