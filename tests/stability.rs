//! Hard cases stay numerically stable (issue 5). Each runs with the invariants of
//! `common::run_checked` asserted after every step: nothing NaN or infinite, humidity within
//! [h_b, h0], total moisture never rising, every equilibrium reaching its tolerance, intact
//! displacements bounded by dx.
//!
//! Most run at dx = 1 mm (7,845 particles) to fit CI: at the default 0.5 mm C4 alone needs
//! ~1,150 equilibria and about two minutes (measured; it passes). D1 at full resolution is checked in
//! `tests/cracking.rs`.

mod common;

use workbench::solver::mechanics::MechanicsSolverKind;
use workbench::solver::Simulation;

const COARSE: &str = "geometry.dx_mm=1";

/// The seed's fracture law: the figures of the README's first hard-case table were measured
/// under it (the crack band's cases are a test of their own below).
const SEED_LAW: &str = "cracks.model=\"strength\"";

/// What a hard case did, as the README's table gives it (measured with `cargo test --release
/// --test stability -- --nocapture`): equilibria, failed particles, largest displacement.
/// Held within a factor of two of those figures, so that a change of the mechanics shows here
/// even while every invariant still holds. The fracture model of issue 13 will move them:
/// re-measure then.
fn holds(c: &common::RunChecks, equilibria: u64, failed: usize, displacement_um: f64) {
    let within = |got: f64, want: f64| got >= 0.5 * want && got <= 2.0 * want;
    assert!(within(c.solves as f64, equilibria as f64), "{} equilibria, measured {equilibria}", c.solves);
    if failed == 0 {
        assert_eq!(c.failed, 0);
    } else {
        assert!(within(c.failed as f64, failed as f64), "{} failed, measured {failed}", c.failed);
    }
    let um = c.largest_displacement_m * 1e6;
    assert!(um <= 2.0 * displacement_um, "largest displacement {um:.2} µm, measured {displacement_um} µm");
}

fn hard(preset: &str, sets: &[&str]) -> common::RunChecks {
    let sets: Vec<&str> = [SEED_LAW].into_iter().chain(sets.iter().copied()).collect();
    let label = format!("{preset} {}", sets.join(" "));
    common::run_checked(common::config(preset, &sets), &label, false, 0.0).1
}

#[test]
fn very_high_shrinkage() {
    let c = hard("baseline", &[COARSE, "drying.alpha=1e-3"]);
    assert!(c.failed > 0);
    holds(&c, 763, 2397, 19.15);
}

#[test]
fn high_shrinkage_c4() {
    holds(&hard("C4", &[COARSE]), 598, 1710, 7.85);
}

#[test]
fn large_aggregates_b4_at_forty_percent() {
    holds(&hard("B4", &[COARSE, "aggregates.pa=0.4"]), 431, 1188, 3.58);
}

#[test]
fn soft_itz_against_stiff_aggregate() {
    // 72 GPa aggregate against a 5 GPa ITZ: a stiffness contrast of 14.
    holds(&hard("baseline", &[COARSE, "materials.itz.e_gpa=5", "materials.aggregate.e_gpa=72"]), 263, 481, 4.52);
}

#[test]
fn coarse_and_fine_spacing() {
    holds(&hard("baseline", &["geometry.dx_mm=2"]), 275, 494, 4.21);
    // 125,629 particles, the first day (the steepest gradients), with the shrinkage stress but
    // not the failure rounds: with cracking the first six hours alone take ~400 equilibria and
    // seven minutes here (measured, stable; see the README's scaling table).
    let fine =
        hard("baseline", &["geometry.dx_mm=0.25", "drying.t_end_days=1", "effects=[\"diffusion\", \"shrinkage\"]"]);
    holds(&fine, 53, 0, 1.45);
}

#[test]
fn wide_kernel() {
    // h = 2 dx: the mechanics' coarse blocks must widen with the kernel's reach.
    holds(&hard("baseline", &[COARSE, "geometry.h_over_dx=2.0", "drying.t_end_days=7"]), 333, 1065, 2.50);
}

/// docs/model.md §7: the cracking hard cases under the crack band, with the same invariants and
/// damage that never decreases; each softens particles, and the energy it dissipates stays
/// below what cracking every damaged particle through would (G_f·dx per particle, mortar's
/// G_f the largest).
#[test]
fn the_cracking_hard_cases_under_the_crack_band() {
    for (preset, sets) in [
        ("baseline", vec!["drying.alpha=1e-3"]),
        ("C4", vec![]),
        ("B4", vec!["aggregates.pa=0.4"]),
        ("baseline", vec!["materials.itz.e_gpa=5", "materials.aggregate.e_gpa=72"]),
        ("baseline", vec!["geometry.h_over_dx=2.0", "drying.t_end_days=7"]),
    ] {
        let sets: Vec<&str> = [COARSE, "cracks.model=\"crack_band\""].into_iter().chain(sets).collect();
        let (sim, c) = common::run_checked(common::config(preset, &sets), &format!("{preset} {sets:?}"), false, 0.0);
        assert!(c.damaged > 0, "{preset} {sets:?}: nothing softened");
        let energy = sim.dissipated_energy_j_per_m().unwrap();
        let m = &sim.config().materials;
        let gf = m.mortar.fracture_energy_n_per_m.max(m.itz.fracture_energy_n_per_m);
        let bound = c.damaged as f64 * gf * sim.config().dx_m;
        assert!(energy > 0.0 && energy <= bound, "{preset} {sets:?}: {energy} J/m against at most {bound}");
    }
}

/// Dh = 10⁻⁸ m²/s (25 times the baseline): the disk dries in days.
#[test]
fn fast_diffusion_explicit_at_0_9_of_the_bound() {
    // Unset `numerics.dt_s` with the explicit integrator means 0.9 of the stability bound.
    let sets = [
        "geometry.dx_mm=2",
        "drying.dh_m2_per_s=1e-8",
        "numerics.integrator=explicit_euler",
        "drying.t_end_days=3",
        SEED_LAW,
    ];
    let config = common::config("baseline", &sets);
    let mut probe = Simulation::new(config.clone()).unwrap();
    let bound = probe.explicit_bound_s().unwrap();
    probe.step().unwrap();
    assert!((probe.time_s() - 0.9 * bound).abs() < 1e-9 * bound, "the explicit step is not 0.9 of the bound");
    let c = common::run_checked(config, "Dh 1e-8 explicit", false, 0.0).1;
    assert!(c.steps > 100);
    holds(&c, 766, 523, 4.97);
}

#[test]
fn fast_diffusion_implicit_at_one_day_steps() {
    let c = hard(
        "baseline",
        &[COARSE, "drying.dh_m2_per_s=1e-8", "numerics.dt_s=86400", "numerics.integrator=implicit_euler"],
    );
    holds(&c, 211, 1062, 4.78);
}

/// Crank–Nicolson at the same one-day steps (D·Δt/R² = 0.35) is stable but not monotone: its
/// amplification factor tends to −1 for the stiff modes, so the humidity near the surface
/// undershoots h_b by a little and the oscillation decays. Measured, bounded, and documented:
/// for steps far beyond the explicit bound pick `implicit_euler` (which keeps the maximum
/// principle exactly, above).
#[test]
fn crank_nicolson_at_one_day_steps_is_stable_but_undershoots_slightly() {
    let sets = [COARSE, "drying.dh_m2_per_s=1e-8", "numerics.dt_s=86400", "effects=[\"diffusion\"]"];
    let mut sim = Simulation::new(common::config("baseline", &sets)).unwrap();
    let (hb, h0) = (sim.config().h_boundary, sim.config().h0);
    let mut worst = 0.0f64;
    let mut last = f64::INFINITY;
    while sim.step().unwrap().is_some() {
        let m = sim.metrics();
        assert!(sim.humidity().iter().all(|h| h.is_finite()));
        assert!(m.max_humidity <= h0 + 1e-9);
        worst = worst.max((hb - m.min_humidity) / (h0 - hb));
        last = (hb - m.min_humidity) / (h0 - hb);
    }
    println!(
        "Crank–Nicolson, 1-day steps: worst undershoot {:.3} % of h0 − h_b, at the end {:.2e}",
        worst * 100.0,
        last
    );
    assert!(worst < 0.01, "undershoot {worst}");
    assert!(last < 0.1 * worst, "the oscillation did not decay: {last} at the end, {worst} at worst");
}

#[test]
fn an_explicit_step_above_the_bound_is_refused_naming_it() {
    let sets = ["geometry.dx_mm=2", "drying.dh_m2_per_s=1e-8", "numerics.integrator=explicit_euler"];
    let mut probe = Simulation::new(common::config("baseline", &sets)).unwrap();
    let bound = probe.explicit_bound_s().unwrap();
    let too_big = format!("numerics.dt_s={}", 1.05 * bound);
    let mut all = sets.to_vec();
    all.push(&too_big);
    let message = match Simulation::new(common::config("baseline", &all)) {
        Err(e) => e.to_string(),
        Ok(mut sim) => sim.step().expect_err("a step above the bound must be refused").to_string(),
    };
    assert!(
        message.contains("bound") && message.contains(&format!("{:.3}", bound).chars().take(4).collect::<String>()),
        "{message}"
    );
}

#[test]
fn ten_thousand_steps() {
    // One-minute steps for a week: 10,080 steps.
    let c = hard("baseline", &["geometry.dx_mm=2", "numerics.dt_s=60", "drying.t_end_days=7"]);
    assert!(c.steps >= 10_000, "{} steps", c.steps);
    holds(&c, 671, 321, 2.61);
}

/// A disk in which a third of the particles have failed (every third, so the rest is cut into
/// slivers and fragments) still comes to equilibrium, with finite, bounded displacements.
#[test]
fn a_third_of_the_disk_failed() {
    let sim = Simulation::new(common::config("baseline", &[COARSE, "effects=[\"diffusion\"]"])).unwrap();
    let c = sim.config();
    for solver in [MechanicsSolverKind::TotalLagrangianCg, MechanicsSolverKind::DynamicRelaxation] {
        let mut options = c.mechanics;
        options.solver = solver;
        let mut m = sim.build_mechanics(options);
        let n = sim.particles().n_real;
        let failed: Vec<usize> = (0..n).filter(|i| i % 3 == 0).collect();
        m.fail(&failed);
        // Strong, uneven drying: the outer half at the boundary humidity.
        let h: Vec<f64> = (0..n)
            .map(|i| if sim.particles().radius_of(i) > 0.5 * sim.particles().radius { c.h_boundary } else { c.h0 })
            .collect();
        m.set_humidity(&h, c.h0);
        let r = m.solve();
        assert!(r.converged, "{solver:?}: {r:?}");
        let worst = m
            .displacement()
            .iter()
            .zip(m.intact())
            .filter(|(_, ok)| **ok)
            .map(|(u, _)| u[0].hypot(u[1]))
            .fold(0.0, f64::max);
        assert!(m.stress().iter().flatten().all(|v| v.is_finite()), "{solver:?}: stress not finite");
        assert!(worst.is_finite() && worst < c.dx_m, "{solver:?}: displacement {worst}");
        println!("{solver:?}: third failed: {} iterations, largest displacement {:.2} µm", r.iterations, worst * 1e6);
    }
}

/// The seed's formulation on a hard case: it, too, stays finite and reports what it does not
/// converge.
#[test]
fn seeds_formulation_on_large_aggregates() {
    let label = "B4 dynamic relaxation";
    let c = common::run_checked(
        common::config("B4", &["geometry.dx_mm=2", "mechanics.solver=dynamic_relaxation", SEED_LAW]),
        label,
        true,
        0.0,
    )
    .1;
    holds(&c, 266, 503, 4.46);
}

/// The sea's hard cases (issue 14), under the crack band with every invariant of
/// `common::run_checked`: a record that jumps from drying to water and back, Bažant–Najjar's
/// diffusivity at its steepest (n = 16), and a surface factor of Bi = 10⁴.
#[test]
fn the_environments_hard_cases() {
    let dir = tempfile::tempdir().unwrap();
    let jumps = common::record_preset(
        dir.path(),
        "time_days,humidity\n0,0.45\n3,0.45\n3,1.0\n5,1.0\n5,0.45\n",
        "",
        &[COARSE, "drying.t_end_days=8", "drying.surface_factor_m_per_s=1e-8"],
    )
    .unwrap()
    .to_config();
    let probe = common::config("baseline", &[]);
    let bi_1e4 = format!("drying.surface_factor_m_per_s={}", 1e4 * probe.dh_m2_per_s / probe.radius_m);
    let cases = [
        ("a record with jumps", jumps),
        (
            "Bažant–Najjar, n = 16",
            common::config(
                "baseline",
                &[COARSE, "drying.diffusivity_model=bazant_najjar", "drying.diffusivity_n=16", "drying.t_end_days=28"],
            ),
        ),
        ("Bi = 1e4", common::config("baseline", &[COARSE, &bi_1e4])),
    ];
    for (label, config) in cases {
        let (sim, c) = common::run_checked(config, label, false, 0.0);
        println!(
            "{label}: {} equilibria, {} cracked through, largest displacement {:.2} µm, {} humidity solves in {} steps",
            c.solves,
            c.failed,
            c.largest_displacement_m * 1e6,
            sim.counts().humidity_solves,
            sim.counts().diffusion_steps
        );
        assert!(sim.warnings().iter().all(|w| !w.contains("Picard")), "{label}: {:?}", sim.warnings());
    }
}

/// A thousand semidiurnal tides at dx = 2 mm, humidity only, through the surface factor:
/// bounded by the tide's humidities, and the periodic state does not drift (the humidity at
/// the end of tide 800 and of tide 1,000 agree to 10⁻⁶).
#[test]
fn a_thousand_tides_stay_bounded_without_drift() {
    let period = 12.42 * 3600.0;
    let config = common::config(
        "baseline",
        &[
            "geometry.dx_mm=2",
            "effects=[\"diffusion\"]",
            // Homogeneous, from the tide's mean humidity: aggregates (D/100) would take years
            // to reach their periodic state, and a start far from it decays as the disk's
            // slowest mode.
            "aggregates.pa=0",
            "drying.h0=0.875",
            "environment.kind=tidal",
            "drying.surface_factor_m_per_s=1e-8",
            "drying.t_end_days=520",
        ],
    );
    let mut sim = Simulation::new(config).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut at_800 = Vec::new();
    for tide in 1..=1000 {
        sim.advance_to(tide as f64 * period).unwrap();
        for &h in sim.humidity() {
            assert!(h.is_finite(), "tide {tide}: humidity not finite");
            lo = lo.min(h);
            hi = hi.max(h);
        }
        if tide == 800 {
            at_800 = sim.humidity().to_vec();
        }
    }
    let drift = sim.humidity().iter().zip(&at_800).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("1,000 tides, dx = 2 mm: h in [{lo:.6}, {hi:.6}], drift from tide 800 to 1,000: {drift:.2e}");
    assert!(lo >= 0.75 - 1e-9 && hi <= 1.0 + 1e-9, "h left [0.75, 1]: [{lo}, {hi}]");
    assert!(drift < 1e-6, "the periodic state drifted by {drift}");
}

/// Issue 15: the cracking hard cases of a long pile — generalised plane strain, creep (the
/// Kelvin chain, and the effective modulus on one case) and ageing on together, under the crack
/// band — keep every invariant, the section's axial force and moments balanced at every step,
/// and dissipate no more than cracking every damaged particle through would.
#[test]
fn the_long_pile_hard_cases_with_creep_and_ageing() {
    let all = "effects=[\"diffusion\", \"shrinkage\", \"cracking\", \"creep\", \"ageing\"]";
    let gps = "mechanics.plane=\"generalized_plane_strain\"";
    for (preset, sets) in [
        ("baseline", vec!["drying.alpha=1e-3"]),
        ("C4", vec![]),
        ("baseline", vec!["materials.itz.e_gpa=5", "materials.aggregate.e_gpa=72"]),
        ("B4", vec!["aggregates.pa=0.4", "creep.model=\"effective_modulus\""]),
        ("baseline", vec!["drying.start_age_days=1"]),
    ] {
        let sets: Vec<&str> = [COARSE, all, gps].into_iter().chain(sets).collect();
        let (mut sim, c) =
            common::run_checked(common::config(preset, &sets), &format!("{preset} {sets:?}"), false, 0.0);
        assert!(c.damaged > 0, "{preset} {sets:?}: nothing softened");
        let energy = sim.dissipated_energy_j_per_m().unwrap();
        let m = &sim.config().materials;
        let gf = m.mortar.fracture_energy_n_per_m.max(m.itz.fracture_energy_n_per_m);
        // Each tooth dissipates what its drop releases, f_t(t)²/E''(t) against the 28-day
        // f_t²/E (docs/model.md §5.3): the bound takes the end's modulus, the softest.
        let last = sim.metrics();
        let (modulus, strength) = (last.modulus_factor.unwrap(), last.strength_factor.unwrap());
        assert!(modulus > 0.0 && modulus <= 1.5 && strength > 0.0, "{last:?}");
        let bound = c.damaged as f64 * gf * sim.config().dx_m * strength.max(1.0).powi(2) / modulus.min(1.0);
        println!("{preset} {sets:?}: {energy:.4} J/m, bound {bound:.4}; modulus {modulus:.3}, strength {strength:.3} of the 28-day");
        assert!(energy > 0.0 && energy <= bound, "{preset} {sets:?}: {energy} J/m against at most {bound}");
    }
}
