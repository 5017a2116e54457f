//! docs/model.md §13: bad presets and bad `--set` values are errors that name the key, the value and
//! the allowed range; one test per kind.

mod common;

use std::path::{Path, PathBuf};

use workbench::config::{self, parse_set, Preset, PresetError};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn load_text(text: &str) -> Result<Preset, PresetError> {
    let dir = tempfile::tempdir().unwrap();
    Preset::load(&write(dir.path(), "scene.toml", text), &[])
}

/// A shipped preset with `--set` overrides.
fn load_preset_with(name: &str, sets: &[&str]) -> Result<Preset, PresetError> {
    let overrides: Vec<_> = sets.iter().map(|s| parse_set(s).unwrap()).collect();
    Preset::load(&common::presets_dir().join(format!("{name}.toml")), &overrides)
}

fn load_with(sets: &[&str]) -> Result<Preset, PresetError> {
    load_preset_with("D1", sets)
}

#[test]
fn every_shipped_preset_loads_and_says_what_it_varies() {
    let listed = config::list(&common::presets_dir()).unwrap();
    for name in common::schemes().iter().chain(std::iter::once(&"baseline".to_string())) {
        let p = common::preset(name, &[]);
        assert!(!p.description().is_empty(), "{name} has no description");
        assert!(listed.iter().any(|(n, d)| n == name && d == p.description()), "{name} not listed");
    }
    // Each scheme differs from the baseline in exactly the value its name says.
    let base = common::preset("baseline", &[]);
    let differing = |name: &str| -> Vec<String> {
        let p = common::preset(name, &[]);
        let base = base.values();
        p.values()
            .into_iter()
            .filter(|(k, v)| k != "description" && k != "inherits" && base.get(k) != Some(v))
            .map(|(k, _)| k.clone())
            .collect()
    };
    assert_eq!(differing("A1"), ["aggregates.pa"]);
    assert_eq!(differing("B4"), ["aggregates.d_max_mm", "aggregates.d_min_mm"]);
    assert_eq!(differing("C3"), ["drying.alpha"]);
    assert_eq!(differing("D1"), ["drying.dh_m2_per_s"]);
    assert!(differing("D2").is_empty());
}

#[test]
fn malformed_toml_names_the_file_and_place() {
    let err = load_text("description = \"x\"\n[drying\nalpha = 1").unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, PresetError::Parse { .. }), "{text}");
    assert!(text.contains("scene.toml") && text.contains("line 2"), "{text}");
}

#[test]
fn unknown_keys_are_named_with_the_known_ones() {
    let err = load_text("[aggregates]\npaa = 0.3").unwrap_err();
    let text = err.to_string();
    assert!(text.contains("`aggregates.paa`") && text.contains("aggregates.pa"), "{text}");
    let err = load_with(&["drying.diffusivity=1e-10"]).unwrap_err();
    assert!(err.to_string().contains("`drying.diffusivity`"), "{err}");
}

#[test]
fn wrong_types_name_key_value_and_expected_type() {
    let err = load_with(&["drying.dh_m2_per_s=\"fast\""]).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, PresetError::WrongType { .. }));
    assert!(text.contains("`drying.dh_m2_per_s`") && text.contains("\"fast\"") && text.contains("a number"), "{text}");
    let err = load_with(&["record.every=2.5"]).unwrap_err();
    assert!(err.to_string().contains("`record.every` = 2.5: expected an integer"), "{err}");
    let err = load_with(&["effects=\"diffusion\""]).unwrap_err();
    assert!(err.to_string().contains("`effects`"), "{err}");
}

#[test]
fn out_of_range_values_name_the_range() {
    let err = load_with(&["drying.dh_m2_per_s=-4e-10"]).unwrap_err();
    assert_eq!(err.to_string(), "key `drying.dh_m2_per_s` = -4e-10 is out of range (allowed: 0 < value ≤ 1e-6)");
    let err = load_with(&["aggregates.pa=1.0"]).unwrap_err();
    assert!(err.to_string().contains("allowed: 0 ≤ value < 1"), "{err}");
    let err = load_with(&["numerics.kernel=gaussian"]).unwrap_err();
    assert!(err.to_string().contains("\"wendland_c2\", \"cubic_spline\""), "{err}");
    let err = load_with(&["effects=[\"diffusion\", \"melting\"]"]).unwrap_err();
    assert!(err.to_string().contains("`effects`") && err.to_string().contains("\"shrinkage\""), "{err}");
}

#[test]
fn inconsistent_values_name_both_keys() {
    let err = load_with(&["aggregates.d_min_mm=30", "aggregates.d_max_mm=20"]).unwrap_err();
    assert!(err.to_string().contains("aggregates.d_min_mm") && err.to_string().contains("d_max_mm"), "{err}");
    let err = load_with(&["drying.h_boundary=1.0", "drying.h0=0.9"]).unwrap_err();
    assert!(err.to_string().contains("drying.h_boundary"), "{err}");
    let err = load_with(&["numerics.diffusion_operator=two_step"]).unwrap_err();
    assert!(err.to_string().contains("ghost_wall"), "{err}");
}

#[test]
fn bad_set_syntax_is_refused() {
    for arg in ["aggregates.pa", "=0.2", "aggregates..pa=1", "effects=[\"diffusion\""] {
        let err = parse_set(arg).unwrap_err();
        assert!(matches!(err, PresetError::BadSet { .. }), "{arg}: {err}");
        assert!(err.to_string().contains(arg), "{err}");
    }
}

#[test]
fn inheritance_errors_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "child.toml", "inherits = \"missing\"\n");
    let err = Preset::load(&p, &[]).unwrap_err();
    assert!(err.to_string().contains("`inherits`") && err.to_string().contains("missing"), "{err}");
    write(dir.path(), "a.toml", "inherits = \"b\"\n");
    let b = write(dir.path(), "b.toml", "inherits = \"a\"\n");
    let err = Preset::load(&b, &[]).unwrap_err();
    assert!(err.to_string().contains("inherits from itself"), "{err}");
}

#[test]
fn a_missing_preset_is_named() {
    let err = config::locate("Z9", &common::presets_dir()).unwrap_err();
    assert!(err.to_string().contains("`Z9`") && err.to_string().contains("Z9.toml"), "{err}");
    let out = common::workbench().args(["--preset", "Z9"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no preset named `Z9`"));
}

/// The CLI passes each of these errors through with a non-zero exit and nothing written.
#[test]
fn cli_reports_bad_values_and_unreachable_structures() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("x.rrd");
    let cases: [(&[&str], &str); 4] = [
        (
            &["--set", "drying.dh_m2_per_s=-1"],
            "key `drying.dh_m2_per_s` = -1 is out of range (allowed: 0 < value ≤ 1e-6)",
        ),
        (
            &["--set", "aggregates.pa=0.75", "--set", "aggregates.d_min_mm=30", "--set", "aggregates.d_max_mm=40"],
            "aggregates.pa = 0.75 cannot be reached",
        ),
        (
            &[
                "--set",
                "numerics.integrator=explicit_euler",
                "--set",
                "numerics.dt_s=3600",
                "--set",
                "geometry.dx_mm=2",
            ],
            "is above the explicit stability bound",
        ),
        (&["--set", "effects=[\"diffusion\",\"diffusion\"]"], "`effects`"),
    ];
    for (args, expected) in cases {
        let out =
            common::workbench().args(["--preset", "D1", "--quiet", "--save"]).arg(&rrd).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!rrd.exists(), "{args:?} left a recording");
    }
}

/// docs/model.md §7: the fracture keys' bad values name the key, the value and what is allowed.
#[test]
fn fracture_and_strip_errors_name_the_key_and_the_range() {
    let err = load_with(&["materials.mortar.gf_n_per_m=0"]).unwrap_err();
    assert!(
        err.to_string().contains("`materials.mortar.gf_n_per_m` = 0") && err.to_string().contains("0 < value"),
        "{err}"
    );
    let err = load_with(&["cracks.model=\"cohesive\""]).unwrap_err();
    assert!(err.to_string().contains("\"strength\", \"crack_band\""), "{err}");
    let err = load_with(&["cracks.model=\"crack_band\"", "mechanics.solver=\"dynamic_relaxation\""]).unwrap_err();
    assert!(err.to_string().contains("cracks.model") && err.to_string().contains("total_lagrangian_cg"), "{err}");
    // The crack band is the default: the seed's solver alone asks for the seed's law, by name.
    let err = load_with(&["mechanics.solver=\"dynamic_relaxation\""]).unwrap_err();
    assert!(err.to_string().contains("cracks.model") && err.to_string().contains("\"strength\""), "{err}");
    assert!(load_with(&["mechanics.solver=\"dynamic_relaxation\"", "cracks.model=\"strength\""]).is_ok());
    let err = load_with(&["cracks.softening=\"bilinear\""]).unwrap_err();
    assert!(err.to_string().contains("\"linear\", \"exponential\""), "{err}");
    assert!(load_with(&["cracks.softening=\"exponential\""]).is_ok());
    let err = load_with(&["cracks.min_opening_um=-1"]).unwrap_err();
    assert!(err.to_string().contains("cracks.min_opening_um") && err.to_string().contains("0 ≤ value"), "{err}");
    for bad in ["cracks.max_tooth_drop=0", "cracks.max_tooth_drop=1.5"] {
        let err = load_with(&[bad]).unwrap_err();
        assert!(
            err.to_string().contains("cracks.max_tooth_drop") && err.to_string().contains("0 < value ≤ 1"),
            "{err}"
        );
    }
    assert!(load_with(&["cracks.max_tooth_drop=0.5"]).is_ok());
    let err = load_with(&["cracks.model=\"strength\"", "cracks.max_tooth_drop=0.5"]).unwrap_err();
    assert!(
        err.to_string().contains("cracks.max_tooth_drop") && err.to_string().contains("allowed with it: 1"),
        "{err}"
    );
    let err = load_with(&["cracks.model=\"strength\"", "cracks.min_opening_um=1"]).unwrap_err();
    assert!(
        err.to_string().contains("cracks.min_opening_um") && err.to_string().contains("allowed with it: 0"),
        "{err}"
    );
    assert!(load_with(&["cracks.min_opening_um=0.5"]).is_ok());
    // The band's cells (docs/model.md §7.12): a width in (0, 20] mm, under the crack band only.
    for bad in ["cracks.band_cell_mm=0", "cracks.band_cell_mm=25"] {
        let err = load_with(&[bad]).unwrap_err();
        assert!(err.to_string().contains("cracks.band_cell_mm") && err.to_string().contains("0 < value ≤ 20"), "{err}");
    }
    assert!(load_with(&["cracks.band_cell_mm=2"]).is_ok());
    let err = load_with(&["cracks.model=\"strength\"", "cracks.band_cell_mm=2"]).unwrap_err();
    assert!(
        err.to_string().contains("cracks.band_cell_mm") && err.to_string().contains("allowed with it: unset"),
        "{err}"
    );
    // The cells' width rule (§7.12) needs cells; its name is one of two.
    let err = load_with(&["cracks.band_cell_width=\"crack_share\""]).unwrap_err();
    assert!(
        err.to_string().contains("cracks.band_cell_width") && err.to_string().contains("cracks.band_cell_mm is unset"),
        "{err}"
    );
    assert!(load_with(&["cracks.band_cell_mm=2", "cracks.band_cell_width=\"crack_share\""]).is_ok());
    let err = load_with(&["cracks.band_cell_mm=2", "cracks.band_cell_width=\"chain\""]).unwrap_err();
    assert!(err.to_string().contains("cracks.band_cell_width") && err.to_string().contains("normal_spread"), "{err}");
    // The ring's sliding core is a term of the CG's operator; its name is one of two.
    let ring = |sets: &[&str]| load_preset_with("ring", sets);
    let err = ring(&[
        "ring.core_contact=\"sliding\"",
        "mechanics.solver=\"dynamic_relaxation\"",
        "cracks.model=\"strength\"",
    ])
    .unwrap_err();
    assert!(err.to_string().contains("ring.core_contact") && err.to_string().contains("total_lagrangian_cg"), "{err}");
    let err = ring(&["ring.core_contact=\"glued\""]).unwrap_err();
    assert!(err.to_string().contains("\"bonded\", \"sliding\""), "{err}");
    assert!(ring(&["ring.core_contact=\"sliding\""]).is_ok());
    let strip = |sets: &[&str]| load_preset_with("strip", sets);
    let err = strip(&["strip.width_mm=10.3"]).unwrap_err();
    assert!(err.to_string().contains("strip.width_mm") && err.to_string().contains("whole number"), "{err}");
    let err = strip(&["strip.grip_mm=30"]).unwrap_err();
    assert!(err.to_string().contains("strip.grip_mm") && err.to_string().contains("allowed: 0 to"), "{err}");
    let err = strip(&["aggregates.pa=0.3"]).unwrap_err();
    assert!(err.to_string().contains("aggregates.pa") && err.to_string().contains("no aggregates"), "{err}");
    let err = strip(&["drying.field=\"diffusion\""]).unwrap_err();
    assert!(err.to_string().contains("drying.field") && err.to_string().contains("\"uniform\""), "{err}");
    // A softening law that would snap back within one particle: an error naming G_f's bound.
    let p = strip(&["materials.mortar.gf_n_per_m=0.0001"]).unwrap();
    let err = workbench::solver::Simulation::new(p.to_config()).err().expect("snap-back is refused");
    let text = config::explain_setup_error(&err);
    assert!(
        text.contains("materials.mortar.gf_n_per_m") && text.contains("snap back") && text.contains("allowed: G_f >"),
        "{text}"
    );
}

/// docs/model.md §1–2: the ITZ's thickness and the lattice's angle name their key and range.
#[test]
fn itz_thickness_and_lattice_angle_errors_name_the_key_and_the_range() {
    let err = load_with(&["materials.itz.thickness_mm=0"]).unwrap_err();
    assert!(
        err.to_string().contains("`materials.itz.thickness_mm` = 0") && err.to_string().contains("0 < value"),
        "{err}"
    );
    // D1's smallest aggregate is 2 mm across.
    let err = load_with(&["materials.itz.thickness_mm=1.5"]).unwrap_err();
    assert!(
        err.to_string().contains("materials.itz.thickness_mm")
            && err.to_string().contains("aggregates.d_min_mm / 2 = 1"),
        "{err}"
    );
    let err = load_with(&["geometry.lattice_angle_deg=90"]).unwrap_err();
    assert!(err.to_string().contains("geometry.lattice_angle_deg") && err.to_string().contains("value < 90"), "{err}");
    let strip = load_preset_with("strip", &["geometry.lattice_angle_deg=30"]).unwrap_err();
    assert!(
        strip.to_string().contains("geometry.lattice_angle_deg") && strip.to_string().contains("\"strip\": 0"),
        "{strip}"
    );
    let strip = load_preset_with("strip", &["geometry.jitter=0.2"]).unwrap_err();
    assert!(strip.to_string().contains("geometry.jitter") && strip.to_string().contains("\"strip\": 0"), "{strip}");
    let err = load_with(&["geometry.jitter=0.5"]).unwrap_err();
    assert!(err.to_string().contains("geometry.jitter") && err.to_string().contains("value < 0.5"), "{err}");
}

/// docs/model.md §4.1–4.2: an environment's bad values and bad files name the key, or the file
/// and its line, with what is allowed.
#[test]
fn environment_errors_name_the_key_the_file_and_the_line() {
    let table = |rows: &str| common::record_preset(tempfile::tempdir().unwrap().path(), rows, "", &[]);
    let err = table("time_days,humidity\n0,0.5\n2,0.6\n1,0.7\n").unwrap_err().to_string();
    assert!(err.contains("environment.file") && err.contains("line 4") && err.contains("do not decrease"), "{err}");
    let err = table("time_days,humidity\n0,0.5\n1,1.2\n").unwrap_err().to_string();
    assert!(err.contains("line 3") && err.contains("0 < humidity ≤ 1"), "{err}");
    let err = table("time_days,humidity\n0,0.5\n1;0.6\n").unwrap_err().to_string();
    assert!(err.contains("line 3") && err.contains("two numbers") && err.contains("1;0.6"), "{err}");
    let err = table("time_days,humidity\n").unwrap_err().to_string();
    assert!(err.contains("holds no"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let missing = "description = \"x\"\n[environment]\nkind = \"table\"\nfile = \"nowhere.csv\"\n";
    let err = Preset::load(&write(dir.path(), "scene.toml", missing), &[]).unwrap_err().to_string();
    assert!(err.contains("environment.file") && err.contains("cannot read") && err.contains("nowhere.csv"), "{err}");
    let err = load_with(&["environment.kind=\"table\""]).unwrap_err().to_string();
    assert!(err.contains("environment.file") && err.contains("needs a file"), "{err}");
    for (set, key, allowed) in [
        ("environment.wet_fraction=1.5", "environment.wet_fraction", "0 ≤ value ≤ 1"),
        ("environment.period_h=0", "environment.period_h", "0 < value"),
        ("environment.humidity_dry=0", "environment.humidity_dry", "0 < value ≤ 1"),
        ("drying.surface_factor_m_per_s=0", "drying.surface_factor_m_per_s", "0 < value"),
        ("drying.surface_factor_m_per_s=-1e-8", "drying.surface_factor_m_per_s", "0 < value"),
        ("environment.humidity=1.1", "environment.humidity", "0 < value ≤ 1"),
    ] {
        let err = load_with(&[set]).unwrap_err().to_string();
        assert!(err.contains(key) && err.contains(allowed), "{set}: {err}");
    }
    let err = load_with(&["drying.surface_factor_m_per_s=1e-8", "numerics.boundary=\"ghost_ring\""]).unwrap_err();
    assert!(
        err.to_string().contains("drying.surface_factor_m_per_s") && err.to_string().contains("ghost_wall"),
        "{err}"
    );
    let err = load_with(&["environment.humidity=0.7", "environment.kind=\"tidal\""]).unwrap_err();
    assert!(err.to_string().contains("environment.humidity") && err.to_string().contains("\"constant\""), "{err}");
}

/// docs/model.md §5.2–5.3, §6.1 (issue 15): creep, ageing and the plane name the key and the
/// range — a chain that cannot fit the code with compliances ≥ 0, an age ≤ 0, a plane or a
/// history the chosen solver does not support, an effect without the one it needs.
#[test]
fn creep_ageing_and_plane_errors_name_the_key_and_the_range() {
    let with = |sets: &[&str]| load_with(sets).unwrap_err().to_string();
    let creep = "effects=[\"diffusion\", \"shrinkage\", \"cracking\", \"creep\"]";
    let err = with(&[creep, "creep.retardation_times_days=[0.001, 0.0011, 0.0012]"]);
    assert!(err.contains("creep.retardation_times_days") && err.contains("within 5 %"), "{err}");
    let err = with(&[creep, "creep.retardation_times_days=[10.0, 1.0]"]);
    assert!(err.contains("creep.retardation_times_days") && err.contains("strictly increasing"), "{err}");
    let err = with(&[creep, "creep.retardation_times_days=[0.0, 1.0]"]);
    assert!(err.contains("creep.retardation_times_days") && err.contains("0 < value"), "{err}");
    let err = with(&[creep, "creep.retardation_times_days=[]"]);
    assert!(err.contains("creep.retardation_times_days") && err.contains("1 to 12 numbers"), "{err}");
    let err = with(&["drying.start_age_days=0"]);
    assert!(err.contains("`drying.start_age_days` = 0") && err.contains("0 < value"), "{err}");
    let err = with(&["creep.model=\"maxwell\""]);
    assert!(err.contains("\"effective_modulus\", \"kelvin_chain\""), "{err}");
    let err = with(&["creep.aging_coefficient=0"]);
    assert!(err.contains("creep.aging_coefficient") && err.contains("0 < value ≤ 1"), "{err}");
    let err = with(&["ageing.cement_s=-0.1"]);
    assert!(err.contains("ageing.cement_s"), "{err}");
    let err = with(&["effects=[\"diffusion\", \"creep\"]"]);
    assert!(err.contains("\"creep\" needs \"shrinkage\""), "{err}");
    let seeds = ["mechanics.solver=\"dynamic_relaxation\"", "cracks.model=\"strength\""];
    let err = with(&[seeds[0], seeds[1], "mechanics.plane=\"generalized_plane_strain\""]);
    assert!(err.contains("mechanics.plane") && err.contains("allowed: \"plane_strain\""), "{err}");
    let err = with(&[seeds[0], seeds[1], "effects=[\"diffusion\", \"shrinkage\", \"ageing\"]"]);
    assert!(err.contains("effects") && err.contains("total_lagrangian_cg"), "{err}");
    let err = with(&["mechanics.plane=\"plane_stress\""]);
    assert!(err.contains("\"plane_strain\", \"generalized_plane_strain\""), "{err}");
}
