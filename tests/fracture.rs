//! docs/model.md §7.4: the crack band against answers known in advance, on the gripped strip of
//! `presets/strip.toml` (uniform shrinkage e = α Δh, plane strain, ends held in x).
//!
//! - Before cracking the strip is in the uniform state σ_xx = E e/(1 − ν), so its first crack
//!   forms at the weaker zone's strength: the stress of the step that cracks is within 2 % of it
//!   (the steps raise the stress 1.3 % of f_t each there).
//! - After the crack has opened through, the energy dissipated per metre of thickness is
//!   G_f × W (within 5 %), whatever dx is, and the strip carries (almost) nothing.
//! - The stress–shrinkage curves after the peak agree between dx = 1, 0.5 and 0.25 mm.

mod common;

use workbench::solver::Simulation;

/// What one strip run gives.
struct StripRun {
    dx_mm: f64,
    /// Stress (Pa) of the step's equilibrium that first cracked, and the weak zone's strength.
    first_crack_pa: f64,
    weak_strength_pa: f64,
    /// Energy dissipated by the end (J/m) and G_f × W.
    dissipated_j_per_m: f64,
    gf_times_width: f64,
    /// Mean σ_xx (Pa) over the column at x = L/4 at each step, against the humidity drop.
    curve: Vec<(f64, f64)>,
    /// Largest |σ_xx| (Pa) at the end outside the grips.
    residual_pa: f64,
}

fn run_strip(dx_mm: f64) -> StripRun {
    let dx = format!("geometry.dx_mm={dx_mm}");
    let config = common::config("strip", &[dx.as_str()]);
    let strength = config.materials.mortar.tensile_strength_pa.unwrap();
    let gf = config.materials.mortar.fracture_energy_n_per_m;
    let workbench::solver::Shape::Strip(strip) = config.shape else { panic!("the strip preset is a strip") };
    let (h0, youngs, nu) =
        (config.h0, config.materials.mortar.youngs_modulus_pa, config.materials.mortar.poisson_ratio);
    let alpha = config.alpha;
    let mut sim = Simulation::new(config).unwrap();
    let p = sim.particles().clone();
    let n = p.n_real;
    let end = p.x[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // The column nearest x = L/4, away from the crack and the grips.
    let quarter =
        (0..n).map(|i| p.x[i]).min_by(|a, b| (a - 0.25 * end).abs().total_cmp(&(b - 0.25 * end).abs())).unwrap();
    let column: Vec<usize> = (0..n).filter(|&i| (p.x[i] - quarter).abs() < 1e-12).collect();
    let mut first_crack_pa = None;
    let mut curve = Vec::new();
    let mut damaged_before = false;
    let mut worst_elastic = 0.0f64;
    while let Some(report) = sim.step().unwrap() {
        let m = sim.mechanics().unwrap();
        let stress = m.stress();
        let mean_sxx = column.iter().map(|&i| stress[i][0]).sum::<f64>() / column.len() as f64;
        let dh = h0 - sim.humidity()[0];
        if !damaged_before {
            // The uniform elastic state, as long as nothing has cracked (checked at the steps
            // that solved: below `mechanics.strain_tolerance` a step keeps the last stresses).
            if report.fracture.events == 0 && !report.equilibria.is_empty() {
                let exact = youngs * alpha * dh / (1.0 - nu);
                worst_elastic = worst_elastic.max((mean_sxx / exact - 1.0).abs());
            } else if report.fracture.events > 0 {
                first_crack_pa = report.fracture.first_round_peak_pa;
                damaged_before = true;
            }
        }
        curve.push((dh, mean_sxx));
        assert!(sim.warnings().is_empty(), "dx {dx_mm}: {:?}", sim.warnings());
    }
    println!("dx {dx_mm}: before cracking σ_xx at x = L/4 within {:.3} % of E α Δh/(1 − ν)", 100.0 * worst_elastic);
    // The equilibria stop at a relative residual force of 10⁻⁴; the first, smallest loads
    // after a skipped solve land furthest from the exact state.
    assert!(worst_elastic < 0.02, "dx {dx_mm}: σ_xx off the uniform elastic state by {:.2} %", 100.0 * worst_elastic);
    let m = sim.mechanics().unwrap();
    let residual_pa = (0..n).filter(|&i| !strip.grips(p.x[i], end)).map(|i| m.stress()[i][0].abs()).fold(0.0, f64::max);
    StripRun {
        dx_mm,
        first_crack_pa: first_crack_pa.expect("the strip cracks"),
        weak_strength_pa: strip.weak_strength_ratio * strength,
        dissipated_j_per_m: sim.dissipated_energy_j_per_m().unwrap(),
        gf_times_width: gf * strip.width_m,
        curve,
        residual_pa,
    }
}

/// Linear interpolation of a (Δh, σ) curve at Δh.
fn at(curve: &[(f64, f64)], dh: f64) -> f64 {
    let k = curve.partition_point(|c| c.0 < dh).clamp(1, curve.len() - 1);
    let ((x0, y0), (x1, y1)) = (curve[k - 1], curve[k]);
    y0 + (y1 - y0) * (dh - x0) / (x1 - x0)
}

#[test]
fn strip_cracks_at_its_strength_and_dissipates_gf_times_width_at_every_dx() {
    let runs: Vec<StripRun> = [1.0, 0.5, 0.25].into_iter().map(run_strip).collect();
    for r in &runs {
        let crack = r.first_crack_pa / r.weak_strength_pa - 1.0;
        let energy = r.dissipated_j_per_m / r.gf_times_width - 1.0;
        println!(
            "dx {} mm: first crack at {:.4} MPa ({:+.2} % of the strength {:.2} MPa); dissipated {:.4} J/m \
             ({:+.2} % of G_f·W = {:.3} J/m); largest |σ_xx| left {:.4} MPa",
            r.dx_mm,
            r.first_crack_pa / 1e6,
            100.0 * crack,
            r.weak_strength_pa / 1e6,
            r.dissipated_j_per_m,
            100.0 * energy,
            r.gf_times_width,
            r.residual_pa / 1e6
        );
        assert!(crack.abs() < 0.02, "dx {}: first crack {:+.2} % off the strength", r.dx_mm, 100.0 * crack);
        assert!(energy.abs() < 0.05, "dx {}: dissipated energy {:+.2} % off G_f·W", r.dx_mm, 100.0 * energy);
        // Cracked through: the strip carries less than 2 % of its strength.
        assert!(r.residual_pa < 0.02 * r.weak_strength_pa, "dx {}: {:.4} MPa left", r.dx_mm, r.residual_pa / 1e6);
    }
    // The softening branch, sampled from just after the peak to the end: the three resolutions
    // agree within 10 % of the strength (RMS).
    let start = runs[0].curve.iter().find(|c| c.1 < 0.9 * runs[0].weak_strength_pa && c.0 > 0.0).unwrap().0;
    let stop = runs.iter().map(|r| r.curve.last().unwrap().0).fold(f64::INFINITY, f64::min);
    for r in &runs[1..] {
        let samples: Vec<f64> = (0..=50)
            .map(|k| start + (stop - start) * k as f64 / 50.0)
            .map(|dh| at(&r.curve, dh) - at(&runs[0].curve, dh))
            .collect();
        let rms = (samples.iter().map(|d| d * d).sum::<f64>() / samples.len() as f64).sqrt();
        println!(
            "post-peak curve dx {} against dx 1: RMS difference {:.2} % of the strength",
            r.dx_mm,
            100.0 * rms / r.weak_strength_pa
        );
        assert!(rms < 0.10 * r.weak_strength_pa, "dx {}: post-peak curves differ by {:.3} MPa RMS", r.dx_mm, rms / 1e6);
    }
}
