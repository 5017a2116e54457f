//! docs/model.md §10.1: humidity in a homogeneous disk against the exact Bessel-series solution.

mod common;

use workbench::solver::verification::exact::DiskDrying;
use workbench::solver::Simulation;

const TAUS: [f64; 3] = [0.01, 0.05, 0.2];

/// Relative L2 errors of (h − h_b) and relative mean-humidity errors at the three Fourier
/// numbers, for the baseline numerics on a homogeneous disk.
fn errors(sets: &[&str]) -> Vec<(f64, f64)> {
    let mut all = vec!["aggregates.pa=0", "effects=[\"diffusion\"]"];
    all.extend_from_slice(sets);
    let config = common::config("baseline", &all);
    let (d, r) = (config.dh_m2_per_s, config.radius_m);
    let exact = DiskDrying::new(config.h0, config.h_boundary, 1e-3);
    let mut sim = Simulation::new(config).unwrap();
    TAUS.iter()
        .map(|&tau| {
            sim.advance_to(tau * r * r / d).unwrap();
            let l2 = common::relative_l2_error(&sim, &exact, tau);
            let mean = (sim.mean_humidity() - exact.mean_humidity(tau)) / exact.mean_humidity(tau);
            (l2, mean)
        })
        .collect()
}

/// Asserts the L2 errors at the three τ below `bounds` (fractions).
fn assert_below(label: &str, e: &[(f64, f64)], bounds: [f64; 3]) {
    for ((tau, (l2, _)), bound) in TAUS.iter().zip(e).zip(bounds) {
        assert!(*l2 < bound, "{label}: L2 error {:.4} % at τ = {tau}, bound {:.3} %", l2 * 100.0, bound * 100.0);
    }
}

/// Bounds: twice the measured L2 errors 0.102 / 0.066 / 0.070 % and mean errors 0.031 /
/// 0.026 / 0.016 % (`cargo test --release --test diffusion_exact -- --nocapture`). Losing the
/// ghost-wall correction (the plain ring: 1.4 %) or the kernel correction fails them.
#[test]
fn default_numerics_match_the_bessel_solution_at_half_a_millimetre() {
    let e = errors(&[]);
    for (tau, (l2, mean)) in TAUS.iter().zip(&e) {
        println!(
            "dx = 0.5 mm, Dt/R² = {tau}: relative L2 error {:.4} %, mean humidity error {:+.4} %",
            l2 * 100.0,
            mean * 100.0
        );
    }
    assert_below("defaults, dx = 0.5 mm", &e, [0.0021, 0.0014, 0.0014]);
    for ((tau, (_, mean)), bound) in TAUS.iter().zip(&e).zip([0.00062, 0.00052, 0.00033]) {
        assert!(mean.abs() < bound, "mean error {mean} at τ = {tau}, bound {bound}");
    }
}

#[test]
fn error_falls_as_the_lattice_refines() {
    let mut previous: Option<Vec<(f64, f64)>> = None;
    for dx in ["2", "1", "0.5"] {
        let set = format!("geometry.dx_mm={dx}");
        let e = errors(&[&set]);
        println!(
            "dx = {dx} mm: L2 errors {}",
            e.iter().map(|(l2, _)| format!("{:.4} %", l2 * 100.0)).collect::<Vec<_>>().join(", ")
        );
        // Twice the measured 0.723 / 0.408 / 0.470 % (2 mm), 0.239 / 0.143 / 0.161 % (1 mm).
        match dx {
            "2" => assert_below("dx = 2 mm", &e, [0.0145, 0.0082, 0.0094]),
            "1" => assert_below("dx = 1 mm", &e, [0.0048, 0.0029, 0.0033]),
            _ => {}
        }
        if let Some(prev) = &previous {
            for (k, ((l2, _), (l2_prev, _))) in e.iter().zip(prev).enumerate() {
                assert!(l2 < l2_prev, "τ = {}: error {l2} at dx = {dx} mm is not below {l2_prev}", TAUS[k]);
            }
        }
        previous = Some(e);
    }
}

/// The same comparison for the other operator and boundary choices the README quantifies, at
/// dx = 0.5 mm, each held to twice its measured L2 errors (listed with each case, %), and to
/// the right mean within 3 %.
#[test]
fn alternative_numerics_are_reported() {
    let cases: [(Vec<&str>, [f64; 3]); 6] = [
        (vec!["numerics.boundary=ghost_ring"], [1.444, 1.166, 1.625]),
        (vec!["numerics.boundary=fixed_surface"], [1.784, 1.453, 2.053]),
        (vec!["numerics.integrator=implicit_euler"], [0.470, 0.800, 2.970]),
        (vec!["numerics.diffusion_operator=two_step", "numerics.boundary=ghost_ring"], [4.480, 3.577, 4.848]),
        (vec!["numerics.kernel=cubic_spline"], [0.109, 0.070, 0.075]),
        (vec!["numerics.kernel_correction=false"], [0.722, 1.365, 4.476]),
    ];
    for (sets, measured_pct) in cases {
        let e = errors(&sets);
        println!(
            "{}: L2 {}; mean {}",
            sets.join(" "),
            e.iter().map(|(l2, _)| format!("{:.3} %", l2 * 100.0)).collect::<Vec<_>>().join(", "),
            e.iter().map(|(_, m)| format!("{:+.3} %", m * 100.0)).collect::<Vec<_>>().join(", ")
        );
        assert_below(&sets.join(" "), &e, measured_pct.map(|m| 2.0 * m / 100.0));
        for (_, mean) in e {
            assert!(mean.abs() < 0.03, "{sets:?}: mean {mean}");
        }
    }
}

/// docs/model.md §1: particles moved off the lattice at random (`geometry.jitter`) lose the
/// symmetry that the kernel correction and the operator's accuracy rest on: at a quarter of dx
/// the L2 error is 1.09 / 1.34 / 3.89 % at dx = 1 mm and 0.76 / 1.25 / 3.96 % at 0.5 mm, against
/// 0.24 / 0.14 / 0.16 % on the lattice at 1 mm — the plain SPH Laplacian's zeroth-order error on
/// irregular particles, which does not fall with dx. Bounds: twice the 1 mm figures; and the
/// jittered error stays above four times the lattice's (`cargo test --release --test
/// diffusion_exact jitter -- --nocapture`).
#[test]
fn a_jittered_arrangement_costs_accuracy() {
    let mut all = Vec::new();
    for (dx, set) in [("1", "geometry.jitter=0"), ("1", "geometry.jitter=0.25"), ("0.5", "geometry.jitter=0.25")] {
        let e = errors(&[&format!("geometry.dx_mm={dx}"), set]);
        for (tau, (l2, mean)) in TAUS.iter().zip(&e) {
            println!(
                "dx = {dx} mm, {set}, Dt/R² = {tau}: relative L2 error {:.4} %, mean humidity error {:+.4} %",
                l2 * 100.0,
                mean * 100.0
            );
        }
        all.push(e);
    }
    assert_below("jitter 0.25, dx = 1 mm", &all[1], [0.022, 0.027, 0.078]);
    for k in 0..TAUS.len() {
        assert!(all[1][k].0 > 4.0 * all[0][k].0 && all[2][k].0 > 2.0 * all[0][k].0, "τ = {}", TAUS[k]);
    }
}
