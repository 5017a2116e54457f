//! docs/model.md §4: the discrete maximum principle h ∈ [h_b, h0] over whole drying runs with
//! aggregates, for both operators and all integrators, and total moisture falling.
//!
//! The single-pass operator is an M-matrix, so backward Euler and the explicit step below its
//! bound keep the principle exactly; what the implicit solve leaves is bounded by its residual
//! tolerance (1e-8, and ‖error‖ ≤ ‖residual‖ because I + θ dt A ≥ I). Crank–Nicolson is not
//! monotone in theory; its overshoot is measured here. The seed's two-step operator is not
//! monotone at all where the diffusivity jumps (aggregate/ITZ): its excursion is measured,
//! printed and bounded with the measured figure, never clamped.

mod common;

use workbench::solver::Simulation;

struct Excursion {
    below: f64,
    above: f64,
    moisture_monotone: bool,
    steps: u64,
}

fn whole_run(preset: &str, sets: &[&str]) -> Excursion {
    let mut all = vec!["effects=[\"diffusion\"]"];
    all.extend_from_slice(sets);
    let mut sim = Simulation::new(common::config(preset, &all)).unwrap();
    let (hb, h0) = (sim.config().h_boundary, sim.config().h0);
    let mut e = Excursion { below: 0.0, above: 0.0, moisture_monotone: true, steps: 0 };
    let mut moisture = sim.metrics().total_moisture_m2;
    while sim.step().unwrap().is_some() {
        let m = sim.metrics();
        assert!(m.min_humidity.is_finite() && m.max_humidity.is_finite(), "non-finite humidity");
        e.below = e.below.max(hb - m.min_humidity);
        e.above = e.above.max(m.max_humidity - h0);
        e.moisture_monotone &= m.total_moisture_m2 <= moisture * (1.0 + 1e-12);
        moisture = m.total_moisture_m2;
    }
    assert!(sim.warnings().is_empty(), "{:?}", sim.warnings());
    e.steps = sim.step_count();
    println!(
        "{preset} {}: {} steps, below h_b by {:.3e}, above h0 by {:.3e}",
        sets.join(" "),
        e.steps,
        e.below,
        e.above
    );
    e
}

const SOLVER_TOLERANCE: f64 = 1e-8;

#[test]
fn single_pass_implicit_integrators_keep_the_bounds() {
    for integrator in ["crank_nicolson", "implicit_euler"] {
        for preset in ["baseline", "A4", "B4"] {
            let set = format!("numerics.integrator={integrator}");
            let e = whole_run(preset, &[&set]);
            assert!(e.below <= SOLVER_TOLERANCE && e.above <= SOLVER_TOLERANCE, "{preset} {integrator}");
            assert!(e.moisture_monotone, "{preset} {integrator}: total moisture rose");
        }
    }
}

#[test]
fn single_pass_explicit_keeps_the_bounds() {
    let e = whole_run("baseline", &["numerics.integrator=explicit_euler", "geometry.dx_mm=1"]);
    assert!(e.below <= 1e-12 && e.above <= 1e-12);
    assert!(e.moisture_monotone);
    assert!(e.steps > 1000, "explicit steps should be many: {}", e.steps);
}

/// Measured (dx = 1 mm, baseline aggregates): the two-step operator leaves [h_b, h0] by up to
/// ≈ 0.44 below h_b inside aggregates next to the ITZ, and ≈ 0.05 above h0, with every
/// integrator — the operator, not the time step, does it. The bounds are that figure plus a
/// margin; a change that makes it worse fails here.
#[test]
fn two_step_excursion_is_bounded_by_its_measured_size() {
    for integrator in ["crank_nicolson", "implicit_euler", "explicit_euler"] {
        let set = format!("numerics.integrator={integrator}");
        let e = whole_run(
            "baseline",
            &["numerics.diffusion_operator=two_step", "numerics.boundary=ghost_ring", "geometry.dx_mm=1", &set],
        );
        assert!(e.below <= 0.47 && e.above <= 0.06, "{integrator}: below {} above {}", e.below, e.above);
        assert!(e.moisture_monotone, "{integrator}: total moisture rose");
    }
    // Without aggregates the excursion is the small one near the initial surface jump.
    let e = whole_run(
        "baseline",
        &["numerics.diffusion_operator=two_step", "numerics.boundary=ghost_ring", "aggregates.pa=0"],
    );
    assert!(e.below <= 0.03 && e.above <= SOLVER_TOLERANCE, "homogeneous: below {} above {}", e.below, e.above);
}
