//! docs/model.md §7, seed §4.3 and §5.1: cracking in D1 at the default resolution, checked step by step.

mod common;

use std::collections::HashMap;

use workbench::solver::meso::Phase;
use workbench::solver::Simulation;

#[test]
fn d1_cracks_grow_from_the_surface_and_around_aggregates() {
    let mut sim = Simulation::new(common::config("D1", &[])).unwrap();
    assert_eq!(sim.particles().n_real, 31_417);
    let n = sim.particles().n_real;
    let mut was_failed = vec![false; n];
    let mut previous_length = 0.0f64;
    let mut previous_cracks: Vec<Vec<u32>> = Vec::new();
    let mut merges = 0;
    while sim.step().unwrap().is_some() {
        let phases = sim.phases().to_vec();
        let intact = sim.mechanics().unwrap().intact().to_vec();
        for i in 0..n {
            let failed = !intact[i];
            assert!(!was_failed[i] || failed, "particle {i} healed at step {}", sim.step_count());
            assert!(!(failed && phases[i] == Phase::Aggregate), "aggregate particle {i} failed");
            was_failed[i] = failed;
        }
        let analysis = sim.cracks().unwrap().clone();
        assert!(
            analysis.total_length_m >= previous_length - 1e-12,
            "total crack length fell at step {}: {} → {}",
            sim.step_count(),
            previous_length,
            analysis.total_length_m
        );
        previous_length = analysis.total_length_m;
        // Cracks only grow or merge: each crack of the last step lies inside one crack now.
        let mut crack_of: HashMap<u32, usize> = HashMap::new();
        for (k, c) in analysis.cracks.iter().enumerate() {
            for &p in &c.particles {
                crack_of.insert(p, k);
            }
        }
        let mut absorbed: HashMap<usize, usize> = HashMap::new();
        for c in &previous_cracks {
            let homes: Vec<usize> = c.iter().map(|p| crack_of[p]).collect();
            assert!(homes.windows(2).all(|w| w[0] == w[1]), "a crack split at step {}", sim.step_count());
            *absorbed.entry(homes[0]).or_default() += 1;
        }
        merges += absorbed.values().filter(|&&k| k > 1).map(|k| k - 1).sum::<usize>();
        previous_cracks = analysis.cracks.iter().map(|c| c.particles.clone()).collect();
    }
    assert!(sim.warnings().is_empty(), "{:?}", sim.warnings());
    let p = sim.particles().clone();
    let phases = sim.phases().to_vec();
    let analysis = sim.cracks().unwrap().clone();
    let failed: Vec<usize> = (0..n).filter(|&i| was_failed[i]).collect();
    let near_surface = failed.iter().filter(|&&i| p.radius_of(i) > 0.8 * p.radius).count();
    let dominant: Vec<_> = analysis.cracks.iter().filter(|c| c.length_m >= 10e-3).collect();
    println!(
        "D1: {} failed ({} mortar, {} ITZ), {} cracks ≥ 2dx, total {:.1} mm, longest {:.1} mm, {} dominant ({} touch an ITZ), \
         {:.0} % of failures in the outer 10 mm (36 % of the area), {} merges",
        failed.len(),
        analysis.failed_by_phase[Phase::Mortar.index()],
        analysis.failed_by_phase[Phase::Itz.index()],
        analysis.count,
        analysis.total_length_m * 1e3,
        analysis.longest_m * 1e3,
        dominant.len(),
        dominant.iter().filter(|c| c.touches_itz).count(),
        100.0 * near_surface as f64 / failed.len() as f64,
        merges
    );
    assert!(analysis.count > 0, "no cracks formed");
    assert!(analysis.cracks.iter().any(|c| c.reaches_surface), "no crack reaches the surface");
    assert_eq!(analysis.failed_by_phase[Phase::Aggregate.index()], 0);
    assert!(phases.iter().zip(&was_failed).all(|(ph, f)| !f || *ph != Phase::Aggregate));
    // Seed §5.1: most failures near the surface; dominant cracks connect to aggregates.
    assert!(near_surface * 2 > failed.len(), "only {near_surface} of {} failures near the surface", failed.len());
    assert!(dominant.iter().any(|c| c.touches_itz), "no dominant crack touches an ITZ");
}

/// A metric's regression band: mean ± 3 standard deviations across seeds.
struct Band {
    name: &'static str,
    mean: f64,
    sd: f64,
}

impl Band {
    fn check(&self, value: f64) {
        let (lo, hi) = (self.mean - 3.0 * self.sd, self.mean + 3.0 * self.sd);
        println!("{}: {value:.4} (band {lo:.4} to {hi:.4})", self.name);
        assert!((lo..=hi).contains(&value), "{} = {value} left its band [{lo}, {hi}]", self.name);
    }
}

/// D1's crack metrics at dx = 1 mm stay within the spread the random structure gives them.
/// The bands were measured once over seeds 1–6 (`workbench --preset D1 --set geometry.dx_mm=1
/// --set seed=K --summary …`, the final step of each): failed fraction 0.1279 ± 0.0119, cracks
/// 38.0 ± 3.1, length 964 ± 98 mm, dominant 10.67 ± 0.82. A change of the fracture model will
/// move them (issue 13): re-measure the bands then, keep the mechanism.
#[test]
fn d1_crack_metrics_at_1_mm_stay_in_their_seed_bands() {
    let mut sim = Simulation::new(common::config("D1", &["geometry.dx_mm=1"])).unwrap();
    while sim.step().unwrap().is_some() {}
    let m = sim.metrics();
    Band { name: "failed fraction", mean: 0.127873, sd: 0.0118831 }.check(m.failed_fraction.unwrap());
    Band { name: "crack count", mean: 38.0, sd: 3.09839 }.check(m.crack_count.unwrap() as f64);
    Band { name: "crack length (mm)", mean: 964.36, sd: 97.8537 }.check(m.crack_length_mm.unwrap());
    Band { name: "dominant cracks", mean: 10.6667, sd: 0.816497 }.check(m.dominant_cracks.unwrap() as f64);
}
