//! Issue 5: a property test over random valid presets at coarse resolution. Whatever the
//! aggregates, kernel, smoothing length, operator, boundary, integrator, diffusivity and
//! shrinkage, under either fracture law, in either plane and with or without creep and ageing,
//! a run keeps the invariants of the hard-case suite
//! (`common::run_checked`, damage never decreasing among them).

mod common;

use proptest::prelude::*;

/// A random valid scene as `--set` overrides on the baseline.
fn scene() -> impl Strategy<Value = Vec<String>> {
    let numerics = prop_oneof![
        Just(("single_pass", "ghost_wall", "crank_nicolson")),
        Just(("single_pass", "ghost_ring", "implicit_euler")),
        Just(("single_pass", "fixed_surface", "crank_nicolson")),
        Just(("two_step", "ghost_ring", "crank_nicolson")),
        Just(("single_pass", "ghost_wall", "explicit_euler")),
        Just(("two_step", "fixed_surface", "explicit_euler")),
    ];
    (
        (2.0f64..3.0, 1.2f64..2.0, prop_oneof![Just("wendland_c2"), Just("cubic_spline")]),
        (0.0f64..0.35, 2.0f64..5.0, 2.0f64..15.0, 0u32..1000),
        (-10.0f64..-8.0, -5.0f64..-3.0, 0.5f64..4.0),
        numerics,
        prop_oneof![3 => Just("total_lagrangian_cg"), 1 => Just("dynamic_relaxation")],
        (
            prop_oneof![Just("strength"), Just("crack_band")],
            prop_oneof![Just("own_side"), Just("kernel")],
            prop_oneof![Just("plane_strain"), Just("generalized_plane_strain")],
        ),
        prop_oneof![Just(""), Just(", \"creep\""), Just(", \"ageing\""), Just(", \"creep\", \"ageing\"")],
        prop_oneof![Just("kelvin_chain"), Just("effective_modulus")],
    )
        .prop_map(
            |(
                (dx, h_over_dx, kernel),
                (pa, d_min, d_span, seed),
                (log_dh, log_alpha, days),
                (op, boundary, integrator),
                solver,
                (model, interface_strain, plane),
                time,
                creep_model,
            )| {
                // The crack band and generalised plane strain are defined for the
                // total-Lagrangian operator only.
                let model = if solver == "dynamic_relaxation" { "strength" } else { model };
                let plane = if solver == "dynamic_relaxation" { "plane_strain" } else { plane };
                // So are creep and ageing (the history is an eigenstress of its operator).
                let time = if solver == "dynamic_relaxation" { "" } else { time };
                // Explicit steps scale with dx²/Dh, and the seed's dynamic relaxation needs
                // thousands of iterations per equilibrium: keep those runs short.
                let days = if integrator == "explicit_euler" {
                    days.min(0.5) * 10f64.powf(-9.0 - log_dh).min(1.0)
                } else {
                    days
                };
                let days = if solver == "dynamic_relaxation" { days.min(0.25) } else { days };
                vec![
                    format!("geometry.dx_mm={dx:.3}"),
                    format!("geometry.h_over_dx={h_over_dx:.3}"),
                    format!("numerics.kernel=\"{kernel}\""),
                    format!("aggregates.pa={pa:.3}"),
                    format!("aggregates.d_min_mm={d_min:.2}"),
                    format!("aggregates.d_max_mm={:.2}", d_min + d_span),
                    format!("seed={seed}"),
                    format!("drying.dh_m2_per_s={:.3e}", 10f64.powf(log_dh)),
                    format!("drying.alpha={:.3e}", 10f64.powf(log_alpha)),
                    format!("drying.t_end_days={days:.3}"),
                    format!("numerics.diffusion_operator=\"{op}\""),
                    format!("numerics.boundary=\"{boundary}\""),
                    format!("numerics.integrator=\"{integrator}\""),
                    format!("mechanics.solver=\"{solver}\""),
                    format!("cracks.model=\"{model}\""),
                    format!("mechanics.interface_strain=\"{interface_strain}\""),
                    format!("mechanics.plane=\"{plane}\""),
                    format!("effects=[\"diffusion\", \"shrinkage\", \"cracking\"{time}]"),
                    format!("creep.model=\"{creep_model}\""),
                ]
            },
        )
}

proptest! {
    // A fixed seed: CI sees the same 16 scenes every run (change it here to explore others).
    #![proptest_config(ProptestConfig {
        cases: 16,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261214),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_valid_scenes_keep_the_invariants(sets in scene()) {
        let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
        let config = common::config("baseline", &refs);
        // The seed's formulation is allowed to stop short of its tolerance (it says so in a
        // warning, which run_checked checks); the default solver is not.
        let allow = sets.iter().any(|s| s.contains("dynamic_relaxation"));
        // Only monotone schemes keep [h_b, h0] exactly. Crank–Nicolson is not monotone at steps
        // far beyond the explicit bound: its stiff modes oscillate (amplification → −1) and the
        // humidity near the surface can dip below h_b while they decay — measured up to ~4 % of
        // h0 − h_b at Dh = 10⁻⁸ with one-day steps. The seed's two-step operator (a Laplacian
        // from two SPH gradients) has negative weights in its wide stencil and no maximum
        // principle at all: across diffusivity jumps, and with Crank–Nicolson's long steps at
        // high Dh, it has been seen half the range below h_b (README, "Known limits"). For it
        // this property asserts only that the humidity stays finite and within one range of
        // the bounds. Implicit Euler and explicit steps with the single-pass operator may not
        // step out at all.
        let slack = if sets.iter().any(|s| s.contains("two_step")) {
            1.0
        } else if sets.iter().any(|s| s.contains("crank_nicolson")) {
            0.05
        } else {
            0.0
        };
        common::run_checked(config, &sets.join(" "), allow, slack);
    }
}
