//! docs/model.md §5.2–5.3 (issue 15): creep and ageing against answers known in advance, on the
//! gripped mortar strip of `presets/strip.toml` (ends held in x, free across, plane strain), whose
//! humidity drops at once and stays (`drying.field = "step"`): a shrinkage imposed at t₀ and held,
//! so that without creep or ageing the strip stays at σ_xx = E e/(1 − ν), e = α Δh.
//!
//! With an isotropic creep of constant Poisson's ratio every stress of an imposed-strain problem
//! follows one scalar law (the correspondence principle): σ(t) = σ_el R(t, t₀)/E, with R the
//! relaxation function of the compliance J. So the strip's σ_xx, measured at each step, is
//! checked against R computed independently of the solver — from the chain's compliance by
//! quadrature and a fine Volterra solve — and against the closed form of the effective modulus.

mod common;

use workbench::solver::creep::KelvinChain;
use workbench::solver::{Simulation, SimulationConfig};

/// The strip with a held shrinkage, no cracking, the given effects and keys; steps from 1 s
/// growing 20 % a step to a day, each solved.
fn strip(effects: &str, sets: &[&str]) -> SimulationConfig {
    let effects = format!("effects=[\"diffusion\", \"shrinkage\"{effects}]");
    let mut all = vec![
        effects.as_str(),
        "drying.field=\"step\"",
        "drying.alpha=2e-4",
        "drying.t_end_days=28",
        "geometry.dx_mm=1",
        "numerics.dt_initial_s=1",
        "numerics.dt_growth=1.2",
        "numerics.dt_max_s=86400",
        "mechanics.tolerance=1e-10",
        // Every step solved: by default a step re-solves only once the stress has moved by
        // `strain_tolerance`'s worth (docs/model.md §5.1).
        "mechanics.strain_tolerance=0",
    ];
    all.extend_from_slice(sets);
    common::config("strip", &all)
}

/// (time since the drop in days, mean σ_xx over the middle half of the strip in Pa) at each step.
fn history(config: SimulationConfig) -> Vec<(f64, f64)> {
    let mut sim = Simulation::new(config).unwrap();
    let p = sim.particles().clone();
    let n = p.n_real;
    let end = p.x[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let middle: Vec<usize> = (0..n).filter(|&i| p.x[i].abs() < 0.5 * end).collect();
    let mut out = Vec::new();
    while let Some(report) = sim.step().unwrap() {
        assert!(report.equilibria.iter().all(|e| e.converged), "{report:?}");
        let s = sim.mechanics().unwrap().stress();
        out.push((report.time_s / 86_400.0, middle.iter().map(|&i| s[i][0]).sum::<f64>() / middle.len() as f64));
    }
    out
}

/// σ_xx = E e/(1 − ν) of the elastic strip (the grips' corners raise the middle's mean a little:
/// the tests measure against the elastic run itself).
fn elastic_stress(config: &SimulationConfig) -> f64 {
    let m = &config.materials.mortar;
    m.youngs_modulus_pa * config.alpha * (config.h0 - config.h_boundary) / (1.0 - m.poisson_ratio)
}

/// The elastic strip's mean σ_xx over its middle half, the same at every step.
fn elastic_run() -> f64 {
    history(strip("", &[]))[0].1
}

/// R(t, t₀)·/E₂₈ of the chain with a constant elastic modulus, for a unit strain imposed at t₀:
/// Σ_k ½ [J(t_n, t_k) + J(t_n, t_{k−1})] Δσ_k = 1 on a grid graded from t₀ (Bažant's
/// second-order scheme), J·E₂₈ = 1 + the chain's creep compliance by quadrature.
fn relaxation(chain: &KelvinChain, t0: f64, durations: &[f64]) -> Vec<f64> {
    let grid: Vec<f64> =
        std::iter::once(0.0).chain((0..=200).map(|k| 1e-4 * (28.0f64 / 1e-4).powf(k as f64 / 200.0))).collect();
    let j = |t: f64, s: f64| 1.0 + chain.creep_compliance(t0 + t, t0 + s);
    let mut sigma = vec![1.0];
    for n in 1..grid.len() {
        let tn = grid[n];
        let mut known = j(tn, grid[0]) * sigma[0];
        for k in 1..n {
            known += 0.5 * (j(tn, grid[k]) + j(tn, grid[k - 1])) * (sigma[k] - sigma[k - 1]);
        }
        let own = 0.5 * (j(tn, tn) + j(tn, grid[n - 1]));
        sigma.push(sigma[n - 1] + (1.0 - known) / own);
    }
    durations
        .iter()
        .map(|&d| {
            let k = grid.partition_point(|&t| t < d).clamp(1, grid.len() - 1);
            let f = (d - grid[k - 1]) / (grid[k] - grid[k - 1]);
            sigma[k - 1] + f * (sigma[k] - sigma[k - 1])
        })
        .collect()
}

/// Without creep or ageing the held shrinkage holds its elastic stress (the reference of the
/// tests below) at every step to the solver tolerance, within 2 % of E e/(1 − ν) (measured
/// +1.4 %: the grips hold the ends' lateral shrinkage).
#[test]
fn a_held_shrinkage_holds_its_elastic_stress() {
    let config = strip("", &[]);
    let formula = elastic_stress(&config);
    let run = history(config);
    let want = run[0].1;
    println!("the middle half's σ_xx {:.4} MPa, E e/(1 − ν) = {:.4} MPa", want * 1e-6, formula * 1e-6);
    assert!((want / formula - 1.0).abs() < 0.02);
    for (t, s) in run {
        assert!((s / want - 1.0).abs() < 1e-6, "day {t}: {s} against {want}");
    }
}

/// Issue 15: the strip relaxes as the Kelvin chain's relaxation function, within 1 % of the
/// elastic stress from a quarter hour on (the first step ramps the drop over 1 s, and the fastest
/// unit, τ = 15 min, takes part of it; measured worst below 0.2 %), and the relaxation is of the
/// order the restrained-shrinkage tests show (Altoubat & Lange 2001: about half by weeks).
#[test]
fn a_held_shrinkage_relaxes_as_the_chains_relaxation_function() {
    let growth = std::env::var("GROWTH").unwrap_or("1.2".into());
    let g = format!("numerics.dt_growth={growth}");
    let config = strip(", \"creep\"", &[&g]);
    let c = &config.creep;
    let chain = KelvinChain::fit(c.basic, config.ageing.start_age_days, &c.retardation_days).unwrap();
    let want = elastic_run();
    let run = history(config);
    let times: Vec<f64> = run.iter().map(|r| r.0).collect();
    let exact = relaxation(&chain, 7.0, &times);
    let mut worst = 0.0f64;
    for ((t, s), r) in run.iter().zip(&exact) {
        if *t >= 0.01 {
            worst = worst.max((s / want - r).abs());
        }
    }
    let (t_end, s_end) = run[run.len() - 1];
    println!(
        "worst {:.3} % of the elastic stress; at day {t_end:.0} σ/σ_el = {:.3} (exact {:.3})",
        100.0 * worst,
        s_end / want,
        exact[exact.len() - 1]
    );
    assert!(worst < 0.01, "{worst}");
    assert!(s_end / want > 0.3 && s_end / want < 0.8, "{}", s_end / want);
}

/// Issue 15: the effective-modulus option gives σ(t) = σ_el/(1 + χ φ(t, t₀)) at every step, to
/// the solver tolerance.
#[test]
fn the_effective_modulus_reproduces_its_closed_form() {
    let config = strip(", \"creep\"", &["creep.model=\"effective_modulus\""]);
    let (basic, chi) = (config.creep.basic, config.creep.aging_coefficient);
    let want = elastic_run();
    for (t, s) in history(config) {
        let exact = want / (1.0 + chi * basic.coefficient(7.0 + t, 7.0));
        assert!((s / exact - 1.0).abs() < 1e-6, "day {t}: {s} against {exact}");
    }
}

/// Issue 15: ageing in rate form. A strain held from t₀ keeps the stress it was imposed with —
/// the stiffness that grows later belongs to material that solidifies unstressed — and the
/// modulus it was imposed with is MC2010's E(t)/E₂₈ = β_cc^0.5 at the first step's middle (to
/// 2·10⁻⁴ over 28 days); under a
/// shrinkage growing linearly in time the stress is ∫ E(t) de (midpoint rule per step, within
/// 0.5 %). The recorded E and f_t follow the code's formulas at the recorded times.
#[test]
fn ageing_stiffens_what_comes_after_and_follows_the_code() {
    let config = strip(", \"ageing\"", &[]);
    let ageing = config.ageing;
    let want = elastic_run();
    let run = history(config.clone());
    // The first step, 1 s long, at the start age.
    let first = ageing.youngs_factor(ageing.start_age_days + 0.5 / 86_400.0);
    let drift = run.iter().map(|(_, s)| (s / (want * first) - 1.0).abs()).fold(0.0, f64::max);
    println!("held strain under ageing: worst drift {drift:.2e} of its first stress over {} steps", run.len());
    // Not to the solver tolerance: the hourglass penalty (docs/model.md §6) scales with the
    // present modulus in total form, so it stiffens under a held displacement too (measured
    // 8.4·10⁻⁵).
    assert!(drift < 2e-4, "{drift}");
    assert!(first < 0.9, "at 7 days E is {first} of E₂₈");

    // A linear drop over 28 days: σ(t)/σ_el,28 = (1/T) ∫₀ᵗ β_E(t₀ + s) ds.
    let linear = strip(", \"ageing\"", &["drying.field=\"uniform\""]);
    let end = linear.t_end_s / 86_400.0;
    let run = history(linear);
    let integral = |t: f64| {
        let n = 4_000;
        (0..n).map(|k| ageing.youngs_factor(7.0 + (k as f64 + 0.5) * t / n as f64) * t / n as f64).sum::<f64>() / end
    };
    for (t, s) in run.iter().filter(|r| r.0 > 0.1) {
        let exact = want * integral(*t);
        assert!((s / exact - 1.0).abs() < 5e-3, "day {t}: {s} against {exact}");
    }

    let mut sim = Simulation::new(strip(", \"ageing\"", &["drying.t_end_days=3"])).unwrap();
    while sim.step().unwrap().is_some() {
        let m = sim.metrics();
        let age = 7.0 + m.sim_time_s / 86_400.0;
        let beta = (0.25 * (1.0 - (28.0 / age).sqrt())).exp();
        assert!((m.youngs_factor.unwrap() - beta.sqrt()).abs() < 1e-12, "{m:?}");
        assert!((m.strength_factor.unwrap() - beta).abs() < 1e-12, "{m:?}");
    }
}
