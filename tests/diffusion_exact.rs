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

#[test]
fn default_numerics_match_the_bessel_solution_at_half_a_millimetre() {
    let e = errors(&[]);
    for (tau, (l2, mean)) in TAUS.iter().zip(&e) {
        println!(
            "dx = 0.5 mm, Dt/R² = {tau}: relative L2 error {:.4} %, mean humidity error {:+.4} %",
            l2 * 100.0,
            mean * 100.0
        );
        assert!(*l2 < 0.02, "L2 error {l2} at τ = {tau}");
        assert!(mean.abs() < 0.01, "mean error {mean} at τ = {tau}");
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
        if let Some(prev) = &previous {
            for (k, ((l2, _), (l2_prev, _))) in e.iter().zip(prev).enumerate() {
                assert!(l2 < l2_prev, "τ = {}: error {l2} at dx = {dx} mm is not below {l2_prev}", TAUS[k]);
            }
        }
        previous = Some(e);
    }
}

/// The same comparison for the other operator and boundary choices, printed for the record;
/// each must at least converge to the right mean within 3 %.
#[test]
fn alternative_numerics_are_reported() {
    for sets in [
        vec!["numerics.boundary=ghost_ring"],
        vec!["numerics.boundary=fixed_surface"],
        vec!["numerics.integrator=implicit_euler"],
        vec!["numerics.diffusion_operator=two_step", "numerics.boundary=ghost_ring"],
        vec!["numerics.kernel=cubic_spline"],
        vec!["numerics.kernel_correction=false"],
    ] {
        let e = errors(&sets);
        println!(
            "{}: L2 {}; mean {}",
            sets.join(" "),
            e.iter().map(|(l2, _)| format!("{:.3} %", l2 * 100.0)).collect::<Vec<_>>().join(", "),
            e.iter().map(|(_, m)| format!("{:+.3} %", m * 100.0)).collect::<Vec<_>>().join(", ")
        );
        for (l2, mean) in e {
            assert!(l2 < 0.08 && mean.abs() < 0.03, "{sets:?}: L2 {l2}, mean {mean}");
        }
    }
}
