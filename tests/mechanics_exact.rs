//! docs/model.md §10.2–10.3: the quasi-static mechanics against exact elastic solutions.
//!
//! The lattice disk's surface is a staircase, not a circle: at its corners the stress of a
//! single particle departs from the smooth-circle solution by an amount that does not shrink
//! with dx at a fixed number of rows from the surface. So the radial profile (ring averages,
//! one ring per particle row) is compared with the exact σ_r(r), σ_θ(r); pointwise errors are
//! checked beyond a fixed physical depth (2 mm) and as an RMS, and all of them are printed.

mod common;

use workbench::solver::mechanics::{Mechanics, MechanicsOptions, MechanicsSolverKind, Plane, SolveReport};
use workbench::solver::verification::exact::DiskDrying;
use workbench::solver::verification::{radial_drying_errors, radial_drying_exact, StressErrors};
use workbench::solver::Simulation;

fn options(solver: MechanicsSolverKind) -> MechanicsOptions {
    let mut o = common::config("baseline", &[]).mechanics;
    o.solver = solver;
    o.tolerance = 1e-8;
    o.max_iterations = 200_000;
    o
}

/// A homogeneous mortar disk at spacing dx (mm) and its mechanics.
fn homogeneous(dx_mm: f64, solver: MechanicsSolverKind) -> (Simulation, Mechanics) {
    let set = format!("geometry.dx_mm={dx_mm}");
    let sim =
        Simulation::new(common::config("baseline", &["aggregates.pa=0", "effects=[\"diffusion\"]", &set])).unwrap();
    let m = sim.build_mechanics(options(solver));
    (sim, m)
}

/// docs/model.md §10.2. The total-Lagrangian solver reproduces free shrinkage to solver precision
/// (its corrected gradients are exact for the linear field). The seed's plain-SPH formulation
/// does not: its truncated kernels at the surface push on the outer rows, which settle with a
/// spurious stress of the order of EαΔh there; deeper than 3 mm it is small.
///
/// Bounds: twice the figures measured at dx = 1 mm (`cargo test --release --test
/// mechanics_exact -- --nocapture`): total-Lagrangian displacement 4.9·10⁻⁸, stress 2.0·10⁻⁸
/// (1.4·10⁻⁸ deeper than 3 mm); dynamic relaxation 5.3 %, 1.05 and 1.24 %.
#[test]
fn free_shrinkage_contracts_without_stress() {
    for (solver, u_tol, s_tol, deep_tol) in [
        (MechanicsSolverKind::TotalLagrangianCg, 1.0e-7, 4.1e-8, 2.8e-8),
        (MechanicsSolverKind::DynamicRelaxation, 0.107, 2.1, 0.025),
    ] {
        let (sim, mut m) = homogeneous(1.0, solver);
        let c = sim.config();
        let dh = 0.3;
        let h = vec![c.h0 - dh; sim.particles().n_real];
        m.set_humidity(&h, c.h0);
        let report = m.solve();
        assert!(report.converged, "{solver:?}: {report:?}");
        let mat = c.materials.mortar;
        let (e, nu) = (mat.youngs_modulus_pa, mat.poisson_ratio);
        let scale = e * c.alpha * dh;
        let p = sim.particles();
        let (mut worst_u, mut worst_s, mut worst_deep) = (0.0f64, 0.0f64, 0.0f64);
        let expect = -(1.0 + nu) * c.alpha * dh;
        for i in 0..p.n_real {
            let u = m.displacement()[i];
            let err = ((u[0] - expect * p.x[i]).powi(2) + (u[1] - expect * p.y[i]).powi(2)).sqrt();
            worst_u = worst_u.max(err / (expect.abs() * p.radius));
            let s = m.stress()[i];
            let rel = s[0].abs().max(s[1].abs()).max(s[2].abs()) / scale;
            worst_s = worst_s.max(rel);
            if p.radius_of(i) < p.radius - 3e-3 {
                worst_deep = worst_deep.max(rel);
            }
        }
        println!(
            "{solver:?}: {} iterations; worst displacement error {:.3e} of (1+ν)αΔh·R; worst stress {:.3e} of EαΔh, {:.3e} deeper than 3 mm",
            report.iterations, worst_u, worst_s, worst_deep
        );
        assert!(worst_u < u_tol && worst_s < s_tol && worst_deep < deep_tol, "{solver:?}");
    }
}

/// Gives the disk of `sim` the exact radial-drying humidity at τ (docs/model.md §10.1) and
/// solves `m` for it.
fn solve_radial_drying(sim: &Simulation, m: &mut Mechanics, tau: f64) -> (DiskDrying, SolveReport) {
    let c = sim.config();
    let exact_h = DiskDrying::new(c.h0, c.h_boundary, 1e-3);
    let p = sim.particles();
    let h: Vec<f64> = (0..p.n_real).map(|i| exact_h.humidity(p.radius_of(i) / p.radius, tau)).collect();
    m.set_humidity(&h, c.h0);
    let report = m.solve();
    assert!(report.converged, "{report:?}");
    (exact_h, report)
}

fn radial_drying(dx_mm: f64, solver: MechanicsSolverKind) -> StressErrors {
    let (sim, mut m) = homogeneous(dx_mm, solver);
    let tau = 0.02;
    let (exact_h, report) = solve_radial_drying(&sim, &mut m, tau);
    let e = radial_drying_errors(&sim, &m, &exact_h, tau);
    println!(
        "{solver:?} dx = {dx_mm} mm ({} iterations): profile error {:.2} %, outer-row hoop {:+.2} %, centre {:.2} %, pointwise beyond 2 mm {:.2} %, RMS {:.2} % (of σ_θ(R))",
        report.iterations,
        e.profile * 100.0,
        e.surface_hoop * 100.0,
        e.centre * 100.0,
        e.pointwise_deep * 100.0,
        e.rms * 100.0,
    );
    e
}

/// Upper bounds on the errors of radial drying, as fractions of the exact σ_θ(R).
struct Bounds {
    profile: f64,
    surface_hoop: f64,
    pointwise_deep: f64,
    centre: f64,
    rms: f64,
}

fn assert_within(e: &StressErrors, b: &Bounds, label: &str) {
    assert!(e.profile < b.profile, "{label}: profile {e:?}");
    assert!(e.surface_hoop.abs() < b.surface_hoop, "{label}: outer-row hoop {e:?}");
    assert!(e.pointwise_deep < b.pointwise_deep, "{label}: pointwise {e:?}");
    assert!(e.centre < b.centre, "{label}: centre {e:?}");
    assert!(e.rms < b.rms, "{label}: RMS {e:?}");
}

/// Bounds: twice the figures measured (README, "Mechanics against the exact solutions"):
/// dx = 1 mm profile 0.22 %, outer-row hoop −4.4 %, pointwise beyond 2 mm 4.8 %, centre
/// 0.16 %, RMS 0.73 %; dx = 0.5 mm 0.11 %, −5.7 %, 3.9 %, 0.07 %, 0.51 %.
#[test]
fn radial_drying_matches_timoshenko() {
    let coarse = radial_drying(1.0, MechanicsSolverKind::TotalLagrangianCg);
    let fine = radial_drying(0.5, MechanicsSolverKind::TotalLagrangianCg);
    let at_1mm = Bounds { profile: 0.0044, surface_hoop: 0.088, pointwise_deep: 0.096, centre: 0.0032, rms: 0.0146 };
    let at_half = Bounds { profile: 0.0022, surface_hoop: 0.114, pointwise_deep: 0.078, centre: 0.0014, rms: 0.0102 };
    assert_within(&coarse, &at_1mm, "dx = 1 mm");
    assert_within(&fine, &at_half, "dx = 0.5 mm");
    assert!(fine.rms < coarse.rms, "{coarse:?} → {fine:?}");
    assert!(fine.pointwise_deep < coarse.pointwise_deep, "{coarse:?} → {fine:?}");
}

/// The seed's formulation (dynamic relaxation) on the same problem: it converges, and its
/// plain-SPH surface overestimates the outer-row hoop stress. Bounds: twice the measured
/// profile 2.5 %, hoop +20.5 %, pointwise 12.4 %, centre 2.4 %, RMS 2.5 % at dx = 1 mm; and it
/// is measurably worse than the total-Lagrangian solver (its hoop error is positive, not a
/// few per cent low).
#[test]
fn radial_drying_with_the_seeds_formulation() {
    let e = radial_drying(1.0, MechanicsSolverKind::DynamicRelaxation);
    let b = Bounds { profile: 0.05, surface_hoop: 0.41, pointwise_deep: 0.249, centre: 0.049, rms: 0.05 };
    assert_within(&e, &b, "dynamic relaxation, dx = 1 mm");
    assert!(e.surface_hoop > 0.10, "{e:?}");
}

/// docs/model.md §1: turning the lattice against the scene (`geometry.lattice_angle_deg`)
/// turns every pair's geometry with it, so a radial problem gives the same radial profile to
/// solver precision, and the lattice form of the operator still finds its stencil.
#[test]
fn a_turned_lattice_gives_the_same_radial_drying() {
    let run = |angle: &str| {
        let set = ["aggregates.pa=0", "effects=[\"diffusion\"]", "geometry.dx_mm=1", angle];
        let sim = Simulation::new(common::config("baseline", &set)).unwrap();
        let mut m = sim.build_mechanics(options(MechanicsSolverKind::TotalLagrangianCg));
        let c = sim.config();
        let exact_h = DiskDrying::new(c.h0, c.h_boundary, 1e-3);
        let p = sim.particles();
        let h: Vec<f64> = (0..p.n_real).map(|i| exact_h.humidity(p.radius_of(i) / p.radius, 0.02)).collect();
        m.set_humidity(&h, c.h0);
        let report = m.solve();
        assert!(report.converged, "{angle}: {report:?}, lattice form {}", m.lattice_operator());
        (radial_drying_errors(&sim, &m, &exact_h, 0.02), m.lattice_operator())
    };
    let (aligned, _) = run("geometry.lattice_angle_deg=0");
    let (turned, lattice_form) = run("geometry.lattice_angle_deg=30");
    println!("aligned {aligned:?}\nturned  {turned:?}");
    assert!(lattice_form, "the turned lattice fell back to the per-pair operator");
    for (a, t) in [
        (aligned.profile, turned.profile),
        (aligned.surface_hoop, turned.surface_hoop),
        (aligned.centre, turned.centre),
        (aligned.rms, turned.rms),
    ] {
        // The CG tolerance (1e-8 relative residual) bounds the difference.
        assert!((a - t).abs() < 1e-5, "{a} against {t}");
    }
}

/// A homogeneous mortar disk's mechanics in the given plane (dx = 1 mm, tolerance 1e-8).
fn homogeneous_in(plane: Plane) -> (Simulation, Mechanics) {
    let sim = Simulation::new(common::config(
        "baseline",
        &["aggregates.pa=0", "effects=[\"diffusion\"]", "geometry.dx_mm=1"],
    ))
    .unwrap();
    let m = sim.build_mechanics(MechanicsOptions { plane, ..options(MechanicsSolverKind::TotalLagrangianCg) });
    (sim, m)
}

/// docs/model.md §6.1 (issue 15). Under a uniform shrinkage a free homogeneous disk has no
/// stress in any of its four components once its axis may shorten: σ_zz is E α Δh with the
/// axis held (plane strain) and vanishes in generalised plane strain, where the section
/// shortens by α Δh. Bounds: 10⁻⁶ of E α Δh (the solver tolerance is 10⁻⁸; measured below
/// 10⁻⁷), and the plane-strain σ_zz within 10⁻⁶ of E α Δh.
#[test]
fn a_free_disk_shrinks_without_any_stress_once_its_axis_is_free() {
    for plane in [Plane::PlaneStrain, Plane::GeneralizedPlaneStrain] {
        let (sim, mut m) = homogeneous_in(plane);
        let c = sim.config();
        let dh = 0.3;
        m.set_humidity(&vec![c.h0 - dh; sim.particles().n_real], c.h0);
        let report = m.solve();
        assert!(report.converged, "{plane:?}: {report:?}");
        let e = c.materials.mortar.youngs_modulus_pa;
        let scale = e * c.alpha * dh;
        let worst_in_plane =
            m.stress().iter().map(|s| s[0].abs().max(s[1].abs()).max(s[2].abs())).fold(0.0, f64::max) / scale;
        let expect_zz = if plane == Plane::PlaneStrain { scale } else { 0.0 };
        let worst_zz = m.stress_zz().iter().map(|s| (s - expect_zz).abs()).fold(0.0, f64::max) / scale;
        println!(
            "{plane:?}: {} iterations; worst in-plane stress {worst_in_plane:.2e}, worst σ_zz error {worst_zz:.2e} of EαΔh; axial strain {:?}",
            report.iterations,
            m.axial_strain()
        );
        assert!(worst_in_plane < 1e-6 && worst_zz < 1e-6, "{plane:?}");
        if let Some([e0, kx, ky]) = m.axial_strain() {
            assert!((e0 + c.alpha * dh).abs() < 1e-6 * c.alpha * dh, "ε₀ = {e0}");
            assert!(kx.abs() * p_radius(&sim) < 1e-6 * c.alpha * dh && ky.abs() * p_radius(&sim) < 1e-6 * c.alpha * dh);
            assert!(m.axial_imbalance().unwrap() < 1e-8, "{:?}", m.axial_imbalance());
        }
    }
}

fn p_radius(sim: &Simulation) -> f64 {
    sim.particles().radius
}

/// docs/model.md §6.1 (issue 15). Radial drying (τ = 0.02) of a homogeneous disk: σ_zz against
/// the closed forms of a long cylinder — with the axis held, ν(σ_r + σ_θ) − Eε*; free to shorten
/// with zero axial force, E'[(2/R²)∫ε* r dr − ε*] — as an RMS over the particles beyond the two
/// outer rows, relative to the exact surface value. Bound: 2 % (the issue’s); measured 0.19 %
/// (held) and 0.28 % (free) at dx = 1 mm. The axial force and moments vanish to the solver
/// tolerance.
#[test]
fn the_axial_stress_of_radial_drying_matches_the_long_cylinder() {
    for plane in [Plane::PlaneStrain, Plane::GeneralizedPlaneStrain] {
        let (sim, mut m) = homogeneous_in(plane);
        let tau = 0.02;
        let (exact_h, report) = solve_radial_drying(&sim, &mut m, tau);
        let p = sim.particles();
        let exact = radial_drying_exact(&sim, &exact_h, tau);
        let free = plane == Plane::GeneralizedPlaneStrain;
        let scale = exact.axial(p.radius, free);
        let (mut sq, mut count) = (0.0, 0.0);
        for i in 0..p.n_real {
            let r = p.radius_of(i);
            if r < p.radius - 2.0 * p.dx {
                sq += ((m.stress_zz()[i] - exact.axial(r, free)) / scale).powi(2);
                count += 1.0;
            }
        }
        let rms = (sq / count).sqrt();
        println!(
            "{plane:?}: {} iterations; σ_zz RMS error {:.3} % of the exact surface value {:.3} MPa; axial imbalance {:?}",
            report.iterations,
            100.0 * rms,
            scale * 1e-6,
            m.axial_imbalance()
        );
        assert!(rms < 0.02, "{plane:?}: RMS {rms}");
        if free {
            assert!(m.axial_imbalance().unwrap() <= 1e-8, "{:?}", m.axial_imbalance());
        }
    }
}
