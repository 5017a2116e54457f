//! Hard cases stay numerically stable (issue 3): large aggregates, high shrinkage, very high
//! shrinkage. Each runs the whole 28 days with no NaN or infinity, every equilibrium converged
//! or reported as a warning, displacements bounded, humidity within [h_b, h0].
//!
//! They run at dx = 1 mm (7,845 particles) to fit CI: at the default 0.5 mm, C4 alone needs
//! ~1,200 equilibria and ten minutes (measured; it passes). D1 at full resolution is checked in
//! `tests/cracking.rs`.

mod common;

use workbench::solver::Simulation;

/// Runs a scene to the end, checking the invariants after every step; returns the simulation.
pub fn run_checked(preset: &str, sets: &[&str]) -> Simulation {
    let mut sim = Simulation::new(common::config(preset, sets)).unwrap();
    let (hb, h0) = (sim.config().h_boundary, sim.config().h0);
    let dx = sim.config().dx_m;
    let mut unconverged = 0;
    let mut worst_u = 0.0f64;
    while let Some(report) = sim.step().unwrap() {
        let m = sim.metrics();
        assert!(m.min_humidity >= hb - 1e-8 && m.max_humidity <= h0 + 1e-8, "{preset}: humidity left [h_b, h0]");
        let mech = sim.mechanics().unwrap();
        for (k, s) in mech.stress().iter().enumerate() {
            assert!(s.iter().all(|v| v.is_finite()), "{preset}: stress of {k} not finite");
        }
        for (u, ok) in mech.displacement().iter().zip(mech.intact()) {
            assert!(u[0].is_finite() && u[1].is_finite());
            if *ok {
                worst_u = worst_u.max((u[0] * u[0] + u[1] * u[1]).sqrt());
            }
        }
        unconverged += report.equilibria.iter().filter(|e| !e.converged).count();
    }
    // Every unconverged solve was reported.
    let reported = sim.warnings().iter().filter(|w| w.contains("not reached")).count();
    assert_eq!(reported, unconverged, "{preset}: {:?}", sim.warnings());
    println!(
        "{preset} {}: {} steps, {} solves ({} unconverged, all reported), largest displacement {:.2} µm = {:.3} dx, {} failed",
        sets.join(" "),
        sim.step_count(),
        sim.counts().mechanics_solves,
        unconverged,
        worst_u * 1e6,
        worst_u / dx,
        sim.mechanics().unwrap().intact().iter().filter(|ok| !**ok).count()
    );
    assert!(worst_u < dx, "{preset}: displacement {worst_u} m is not below dx");
    sim
}

const COARSE: &str = "geometry.dx_mm=1";

#[test]
fn large_aggregates_b4() {
    run_checked("B4", &[COARSE]);
}

#[test]
fn high_shrinkage_c4() {
    run_checked("C4", &[COARSE]);
}

#[test]
fn very_high_shrinkage() {
    run_checked("baseline", &[COARSE, "drying.alpha=1e-3"]);
}

/// The seed's formulation on a hard case: it, too, stays finite and reports what it does not
/// converge.
#[test]
fn seeds_formulation_on_large_aggregates() {
    run_checked("B4", &["geometry.dx_mm=2", "mechanics.solver=dynamic_relaxation"]);
}
