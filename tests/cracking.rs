//! docs/model.md §7, seed §4.3 and §5.1: cracking in D1 at the default resolution under the
//! default fracture law (the crack band), checked step by step; and D1's crack metrics at
//! dx = 1 mm held to their seed bands under both laws.

mod common;

use std::collections::HashMap;

use workbench::solver::meso::Phase;
use workbench::solver::Simulation;

#[test]
fn d1_cracks_grow_from_the_surface_and_around_aggregates() {
    let mut sim = Simulation::new(common::config("D1", &[])).unwrap();
    assert_eq!(sim.particles().n_real, 31_417);
    let n = sim.particles().n_real;
    // A crack is the damaged set (under the seed's law, its failed particles).
    let mut stiffness = vec![1.0f64; n];
    let mut previous_tree = 0.0f64;
    let mut previous_cracks: Vec<Vec<u32>> = Vec::new();
    let mut merges = 0;
    while sim.step().unwrap().is_some() {
        let phases = sim.phases().to_vec();
        let now = sim.mechanics().unwrap().stiffness().to_vec();
        for i in 0..n {
            assert!(now[i] <= stiffness[i], "particle {i} healed at step {}", sim.step_count());
            assert!(!(now[i] < 1.0 && phases[i] == Phase::Aggregate), "aggregate particle {i} was damaged");
        }
        stiffness = now;
        let analysis = sim.cracks().unwrap().clone();
        // The spanning tree of a growing set never shortens; the skeleton may, where a crack
        // thickens or two run together into one.
        assert!(
            analysis.total_spanning_tree_m >= previous_tree - 1e-12,
            "total spanning tree fell at step {}: {} → {}",
            sim.step_count(),
            previous_tree,
            analysis.total_spanning_tree_m
        );
        previous_tree = analysis.total_spanning_tree_m;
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
    let failed: Vec<usize> = (0..n).filter(|&i| stiffness[i] < 1.0).collect();
    let near_surface = failed.iter().filter(|&&i| p.radius_of(i) > 0.8 * p.radius).count();
    let dominant: Vec<_> = analysis.cracks.iter().filter(|c| c.dominant).collect();
    println!(
        "D1: {} damaged ({} mortar, {} ITZ), {} cracks ≥ 1 mm, skeleton {:.1} mm (spanning tree {:.1} mm), longest {:.1} mm, \
         {} dominant ({} touch an ITZ), {:.0} % of the damage in the outer 10 mm (36 % of the area), {} merges, \
         {:.4} J/m dissipated",
        failed.len(),
        analysis.failed_by_phase[Phase::Mortar.index()],
        analysis.failed_by_phase[Phase::Itz.index()],
        analysis.count,
        analysis.total_length_m * 1e3,
        analysis.total_spanning_tree_m * 1e3,
        analysis.longest_m * 1e3,
        dominant.len(),
        dominant.iter().filter(|c| c.touches_itz).count(),
        100.0 * near_surface as f64 / failed.len() as f64,
        merges,
        sim.dissipated_energy_j_per_m().unwrap()
    );
    assert!(analysis.count > 0, "no cracks formed");
    assert!(analysis.cracks.iter().any(|c| c.reaches_surface), "no crack reaches the surface");
    assert_eq!(analysis.failed_by_phase[Phase::Aggregate.index()], 0);
    assert!(phases.iter().zip(&stiffness).all(|(ph, s)| *s == 1.0 || *ph != Phase::Aggregate));
    // Seed §5.1: most damage near the surface; dominant cracks connect to aggregates.
    assert!(near_surface * 2 > failed.len(), "only {near_surface} of {} damaged near the surface", failed.len());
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

/// D1's crack metrics at dx = 1 mm stay within the spread the random structure gives them,
/// under the default crack band. The bands were measured once over seeds 1–6 (`workbench
/// --preset D1 --set geometry.dx_mm=1 --set seed=K --summary …`, the final step of each, on the
/// commit that read the stress next to an interface from its own side): damaged fraction
/// 0.0874 ± 0.0041, dissipated 0.0403 ± 0.0051 J/m, cracks 63.5 ± 10.4, skeleton length
/// 563 ± 20 mm, dominant 11.7 ± 3.1 (read over the whole kernel they were 0.1117 ± 0.0097,
/// 0.0401 ± 0.0045 J/m, 48.5 ± 7.3, 825 ± 61 mm, 13.3 ± 2.9). A change of the fracture model
/// will move them: re-measure the bands then, keep the mechanism.
#[test]
fn d1_crack_metrics_at_1_mm_stay_in_their_seed_bands() {
    check_crack_band_d1_at_1_mm(&[]);
}

/// docs/model.md §1, §7.6: the lattice turned by 30° against the scene (the aggregates and the
/// disk where they were) gives crack metrics within the spread of the random structure at 0°.
#[test]
fn d1_on_a_lattice_turned_by_30_degrees_stays_in_the_seed_bands() {
    check_crack_band_d1_at_1_mm(&["geometry.lattice_angle_deg=30"]);
}

/// The seed's strength law at dx = 1 mm, seeds 1–6 as above: failed fraction 0.0992 ± 0.0075,
/// cracks 86.7 ± 8.8, skeleton length 537 ± 37 mm, dominant 16.7 ± 1.5 (with the stress read
/// over the whole kernel: 0.1277 ± 0.0122, 51.7 ± 6.1 cracks, 917 ± 84 mm, 9.67 ± 1.03).
#[test]
fn the_seeds_law_in_d1_at_1_mm_stays_in_its_seed_bands() {
    let m = d1_at_1_mm(&["cracks.model=\"strength\""]);
    Band { name: "failed fraction", mean: 0.0991927, sd: 0.00745253 }.check(m.failed_fraction.unwrap());
    Band { name: "crack count", mean: 86.6667, sd: 8.80152 }.check(m.crack_count.unwrap() as f64);
    Band { name: "crack length (mm)", mean: 536.878, sd: 37.1863 }.check(m.crack_length_mm.unwrap());
    Band { name: "dominant cracks", mean: 16.6667, sd: 1.50555 }.check(m.dominant_cracks.unwrap() as f64);
}

/// docs/model.md §7.11: with a failure radius of 5 mm the crack fronts farther apart than that
/// fail in the same round, so D1 needs fewer equilibria than with the default's one front per
/// round, and its crack metrics stay within the seed bands of the default.
#[test]
fn fronts_farther_apart_than_the_failure_radius_fail_together_in_fewer_equilibria() {
    let scene = d1_run_at_1_mm(&[]).counts().mechanics_solves;
    let sim = check_crack_band_d1_at_1_mm(&["cracks.failure_radius_mm=5"]);
    let within = sim.counts().mechanics_solves;
    println!("equilibria: {scene} one front per round, {within} within 5 mm");
    // Measured 374 and 325 (−13 %); at 0.5 mm −22 % (README, "Speed").
    assert!((within as f64) < 0.95 * scene as f64, "{within} equilibria within 5 mm against {scene}");
}

fn d1_run_at_1_mm(sets: &[&str]) -> Simulation {
    let sets: Vec<&str> = ["geometry.dx_mm=1"].into_iter().chain(sets.iter().copied()).collect();
    let mut sim = Simulation::new(common::config("D1", &sets)).unwrap();
    while sim.step().unwrap().is_some() {}
    sim
}

/// The final metrics of a finished run (analysed once), their lattice-axis share printed.
fn final_metrics(sim: &mut Simulation, sets: &[&str]) -> workbench::solver::StepMetrics {
    let m = sim.metrics();
    println!("{sets:?}: share of the interior mortar skeleton on the lattice's axes {:?}", m.lattice_axis_share);
    m
}

fn d1_at_1_mm(sets: &[&str]) -> workbench::solver::StepMetrics {
    final_metrics(&mut d1_run_at_1_mm(sets), sets)
}

fn check_crack_band_d1_at_1_mm(sets: &[&str]) -> Simulation {
    let mut sim = d1_run_at_1_mm(sets);
    let m = final_metrics(&mut sim, sets);
    assert_eq!(m.cracked_fraction, Some(0.0), "drying cracks nothing through in D1");
    Band { name: "damaged fraction", mean: 0.0874442, sd: 0.0040989 }.check(m.damaged_fraction.unwrap());
    Band { name: "dissipated energy (J/m)", mean: 0.0403099, sd: 0.00512118 }
        .check(m.dissipated_energy_j_per_m.unwrap());
    Band { name: "crack count", mean: 63.5, sd: 10.4451 }.check(m.crack_count.unwrap() as f64);
    Band { name: "crack length (mm)", mean: 563.11, sd: 20.4013 }.check(m.crack_length_mm.unwrap());
    Band { name: "dominant cracks", mean: 11.6667, sd: 3.07679 }.check(m.dominant_cracks.unwrap() as f64);
    sim
}
