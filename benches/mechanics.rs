//! Speed of the mechanics (issue 3): µs per particle per iteration of each quasi-static solver
//! at 31,417 particles (D1's meso-structure), on 1 and 2 threads. `cargo bench --bench mechanics`.
//!
//! Each sample is a solve capped at a fixed number of iterations, so the time per iteration
//! (operator, preconditioner and vector updates) is the sample time over the cap.

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use workbench::config::{parse_set, Preset};
use workbench::solver::mechanics::{MechanicsSolverKind, PairRule};
use workbench::solver::Simulation;

const ITERATIONS: usize = 100;

fn iteration(c: &mut Criterion) {
    let sets = ["effects=[\"diffusion\"]"];
    let overrides: Vec<_> = sets.iter().map(|s| parse_set(s).unwrap()).collect();
    let config =
        Preset::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/D1.toml"), &overrides).unwrap().to_config();
    let sim = Simulation::new(config.clone()).unwrap();
    let n = sim.particles().n_real;
    // A drying profile: the outer 5 mm at the boundary humidity.
    let humidity: Vec<f64> =
        (0..n).map(|i| if sim.particles().radius_of(i) > 0.045 { config.h_boundary } else { config.h0 }).collect();
    let mut group = c.benchmark_group("mechanics_iteration");
    group.measurement_time(Duration::from_secs(10)).sample_size(10);
    group.throughput(Throughput::Elements((n * ITERATIONS) as u64));
    // The lattice stencil (default) and the per-pair arrays it replaced, in the same run; and
    // both under the crack band's pair factors, with one particle in seven of the outer 5 mm
    // half softened (the lattice form then reads a factor per pair, docs/model.md §6).
    for (name, solver, coarse, lattice, damaged) in [
        ("total_lagrangian_cg_two_level", MechanicsSolverKind::TotalLagrangianCg, 32, true, false),
        ("total_lagrangian_cg_two_level_pairs", MechanicsSolverKind::TotalLagrangianCg, 32, false, false),
        ("total_lagrangian_cg_two_level_damaged", MechanicsSolverKind::TotalLagrangianCg, 32, true, true),
        ("total_lagrangian_cg_two_level_damaged_pairs", MechanicsSolverKind::TotalLagrangianCg, 32, false, true),
        ("total_lagrangian_cg_jacobi", MechanicsSolverKind::TotalLagrangianCg, 0, true, false),
        ("total_lagrangian_cg_jacobi_pairs", MechanicsSolverKind::TotalLagrangianCg, 0, false, false),
        ("dynamic_relaxation", MechanicsSolverKind::DynamicRelaxation, 0, true, false),
    ] {
        let mut options = config.mechanics;
        options.solver = solver;
        options.coarse_blocks = coarse;
        options.tolerance = 1e-30;
        options.max_iterations = ITERATIONS;
        let mut m = sim.build_mechanics(options);
        if damaged {
            m.set_pair_rule(PairRule::Visibility);
            let softened: Vec<(usize, f64)> =
                (0..n).filter(|&i| i % 7 == 0 && sim.particles().radius_of(i) > 0.045).map(|i| (i, 0.5)).collect();
            m.set_stiffness(&softened);
        }
        m.set_lattice_operator(lattice);
        m.set_humidity(&humidity, config.h0);
        m.solve(); // builds the preconditioner outside the timing
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            group.bench_with_input(BenchmarkId::new(name, format!("{threads}_threads")), &threads, |b, _| {
                pool.install(|| b.iter(|| m.solve()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, iteration);
criterion_main!(benches);
