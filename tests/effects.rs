//! docs/model.md §8: a scene computes only the effects it names, and the counts and timings show it.

mod common;

use workbench::solver::Simulation;

const SMALL: [&str; 2] = ["geometry.dx_mm=2", "drying.t_end_days=3"];

fn run(effects: &str, extra: &[&str]) -> Simulation {
    let set = format!("effects={effects}");
    let mut sets = vec![set.as_str()];
    sets.extend_from_slice(&SMALL);
    sets.extend_from_slice(extra);
    let mut sim = Simulation::new(common::config("D1", &sets)).unwrap();
    while sim.step().unwrap().is_some() {}
    sim
}

#[test]
fn diffusion_only_never_builds_the_mechanics() {
    let mut sim = run("[\"diffusion\"]", &[]);
    assert!(sim.mechanics().is_none());
    let c = sim.counts();
    assert!(c.diffusion_steps > 0);
    assert_eq!((c.mechanics_solves, c.mechanics_iterations, c.failure_checks, c.crack_analyses), (0, 0, 0, 0));
    assert!(sim.timings().mechanics.is_zero() && sim.timings().failure.is_zero());
    let m = sim.metrics();
    assert!(m.max_principal_stress_mpa.is_none() && m.crack_count.is_none() && m.failed_fraction.is_none());
    assert!(sim.damage().is_none());
}

#[test]
fn shrinkage_without_cracking_never_checks_failure() {
    let mut sim = run("[\"diffusion\", \"shrinkage\"]", &[]);
    let c = sim.counts();
    assert_eq!(c.mechanics_solves, c.diffusion_steps, "one equilibrium per humidity step");
    assert!(c.mechanics_iterations > 0);
    assert_eq!((c.failure_checks, c.crack_analyses), (0, 0));
    assert!(sim.timings().failure.is_zero());
    let m = sim.metrics();
    assert!(m.max_principal_stress_mpa.unwrap() > 1.0, "drying stresses the surface");
    assert!(m.crack_count.is_none());
    assert!(sim.mechanics().unwrap().intact().iter().all(|&ok| ok), "nothing fails without cracking");
}

#[test]
fn cracking_checks_failure_after_every_equilibrium() {
    let mut sim = run("[\"diffusion\", \"shrinkage\", \"cracking\"]", &[]);
    let c = sim.counts();
    assert!(c.failure_checks >= c.mechanics_solves, "{c:?}");
    let m = sim.metrics();
    assert!(m.crack_count.is_some() && m.damaged_fraction.unwrap() > 0.0);
}

/// The mechanics is re-solved only when the shrinkage strain moved by more than its tolerance.
#[test]
fn mechanics_is_re_solved_only_when_shrinkage_moved() {
    let every = run("[\"diffusion\", \"shrinkage\"]", &[]);
    let steps = every.counts().diffusion_steps;
    let loose = run("[\"diffusion\", \"shrinkage\"]", &["mechanics.strain_tolerance=1e-5"]);
    let never = run("[\"diffusion\", \"shrinkage\"]", &["mechanics.strain_tolerance=1e-2"]);
    println!(
        "solves per {steps} steps: tolerance 5e-7 → {}, 1e-5 → {}, 1e-2 → {}",
        every.counts().mechanics_solves,
        loose.counts().mechanics_solves,
        never.counts().mechanics_solves
    );
    assert!(loose.counts().mechanics_solves < every.counts().mechanics_solves);
    assert!(loose.counts().mechanics_solves > 0);
    assert_eq!(never.counts().mechanics_solves, 0);
}

/// The binary's summary shows which stages ran.
#[test]
fn summary_timing_shows_the_stages_that_ran() {
    let dir = tempfile::tempdir().unwrap();
    for (effects, mechanics, failure) in
        [("[\"diffusion\"]", false, false), ("[\"diffusion\",\"shrinkage\",\"cracking\"]", true, true)]
    {
        let json = dir.path().join("s.json");
        let out = common::workbench()
            .args(["--preset", "D1", "--quiet", "--force", "--summary"])
            .arg(&json)
            .args(["--set", &format!("effects={effects}"), "--set", "geometry.dx_mm=2", "--set", "drying.t_end_days=2"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["timing"]["mechanics"].as_f64().unwrap() > 0.0, mechanics, "{effects}");
        assert_eq!(v["counts"]["failure_checks"].as_u64().unwrap() > 0, failure, "{effects}");
        assert_eq!(v["steps"][0].get("crack_count").is_some(), failure, "{effects}");
    }
}
