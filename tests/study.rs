//! Issue 5: `workbench study --quick` measures error against wall time. Its CSV must show the
//! errors falling and the times rising as dx falls (trends, not absolute times), mark a Pareto
//! front, and come with the markdown report and the plot.

mod common;

use std::collections::BTreeMap;

use workbench::commands::study::{mark_pareto, Point, Problem, CRACKS_HEADER, POINTS_HEADER};

fn field<'a>(row: &'a BTreeMap<String, String>, key: &str) -> &'a str {
    row.get(key).unwrap_or_else(|| panic!("no column {key}"))
}

/// Splits one CSV line, honouring double quotes.
fn split(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

#[test]
fn quick_study_shows_error_falling_and_cost_rising_with_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::workbench().args(["study", "--quick", "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let text = std::fs::read_to_string(dir.path().join("study.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(header, POINTS_HEADER);
    let keys: Vec<String> = split(header);
    let rows: Vec<BTreeMap<String, String>> =
        lines.map(|l| keys.iter().cloned().zip(split(l)).collect::<BTreeMap<_, _>>()).collect();
    assert!(rows.len() >= 15, "{} points", rows.len());
    // The tide's periodic state (issue 14) too: at δ = 2.4 mm its error is the spacing's.
    for problem in ["humidity", "stress", "tide"] {
        let mut by_dx: Vec<(f64, f64, f64)> = rows
            .iter()
            .filter(|r| field(r, "problem") == problem && field(r, "varied") == "dx")
            .map(|r| {
                let n = |k| field(r, k).parse::<f64>().unwrap();
                (n("dx_mm"), n("error_pct"), n("wall_s"))
            })
            .collect();
        by_dx.sort_by(|a, b| b.0.total_cmp(&a.0));
        println!("{problem}: (dx mm, error %, wall s) {by_dx:?}");
        assert!(by_dx.len() >= 2);
        for w in by_dx.windows(2) {
            assert!(w[1].1 < w[0].1, "{problem}: error does not fall from dx {} to {}: {by_dx:?}", w[0].0, w[1].0);
            assert!(w[1].2 > w[0].2, "{problem}: time does not rise from dx {} to {}: {by_dx:?}", w[0].0, w[1].0);
        }
        let on_front = rows.iter().filter(|r| field(r, "problem") == problem && field(r, "pareto") == "true").count();
        assert!(on_front >= 1, "{problem}: no Pareto point");
        // Every error is a finite, positive measurement.
        for r in rows.iter().filter(|r| field(r, "problem") == problem) {
            let e: f64 = field(r, "error_pct").parse().unwrap();
            assert!(e.is_finite() && e > 0.0, "{r:?}");
        }
    }
    let md = std::fs::read_to_string(dir.path().join("study.md")).unwrap();
    assert!(md.contains("★") && md.contains("Crack metrics") && md.contains("A tide's periodic state"), "{md}");
    check_crack_part(&std::fs::read_to_string(dir.path().join("cracks.csv")).unwrap(), &md);
    let png = std::fs::read(dir.path().join("study.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The outputs are not replaced without --force.
    let again = common::workbench().args(["study", "--quick", "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

/// The crack part runs both fracture laws at two spacings with two seeds each, and its report
/// gives the means of exactly those runs.
fn check_crack_part(csv: &str, md: &str) {
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert_eq!(header, CRACKS_HEADER);
    let keys = split(header);
    let rows: Vec<BTreeMap<String, String>> =
        lines.map(|l| keys.iter().cloned().zip(split(l)).collect::<BTreeMap<_, _>>()).collect();
    let n = |r: &BTreeMap<String, String>, k: &str| field(r, k).parse::<f64>().unwrap();
    for model in ["strength", "crack_band"] {
        let of: Vec<_> = rows.iter().filter(|r| field(r, "model") == model).collect();
        assert_eq!(of.len(), 4, "{model}: {csv}");
        for r in &of {
            assert!(n(r, "cracked_fraction") <= n(r, "damaged_fraction"), "{r:?}");
            assert!(n(r, "crack_length_mm") <= n(r, "crack_spanning_tree_mm") + 1e-9, "{r:?}");
            assert!(
                n(r, "dissipated_energy_j_per_m") >= 0.0 && n(r, "mechanics_iterations") >= n(r, "equilibria"),
                "{r:?}"
            );
            if model == "strength" {
                // The seed's law: damaged means failed means cracked through.
                assert_eq!(field(r, "damaged_fraction"), field(r, "cracked_fraction"), "{r:?}");
                assert_eq!(field(r, "failed_fraction"), field(r, "cracked_fraction"), "{r:?}");
            }
        }
        // The report's mean of the skeleton length at the coarser spacing is the runs' mean.
        let coarse: Vec<f64> = of.iter().filter(|r| n(r, "dx_mm") == 2.0).map(|r| n(r, "crack_length_mm")).collect();
        let mean = coarse.iter().sum::<f64>() / coarse.len() as f64;
        let section = md.split(&format!("`cracks.model = \"{model}\"`")).nth(1).unwrap_or_else(|| panic!("{md}"));
        let row = section.lines().find(|l| l.starts_with("| crack length, skeleton (mm) |")).unwrap();
        let reported: f64 = row.split('|').nth(2).unwrap().split('±').next().unwrap().trim().parse().unwrap();
        println!("{model}: skeleton at dx 2 mm {coarse:?}, mean {mean:.3}, reported {reported}");
        assert!((reported - mean).abs() <= 0.5e-3 * mean.max(1.0), "{row} against {mean}");
    }
}

/// Part 2's plan is checked before part 1 runs: a law the preset does not know, and a list of
/// seeds that matches no list of spacings, are refused at once, naming what to change.
#[test]
fn a_bad_crack_part_is_refused_before_the_study_runs() {
    let dir = tempfile::tempdir().unwrap();
    for (args, expect) in [
        (vec!["--crack-models", "strength,griffith"], "cracks.model"),
        (vec!["--crack-dx", "2,1.5", "--seeds", "1,2,3"], "--seeds"),
        // --set: a value out of its range, and the keys the crack part chooses itself.
        (vec!["--set", "cracks.max_tooth_drop=2"], "cracks.max_tooth_drop"),
        (vec!["--set", "seed=4"], "--seeds"),
        (vec!["--set", "geometry.dx_mm=1"], "--crack-dx"),
        (vec!["--set", "cracks.model=\"strength\""], "--crack-models"),
    ] {
        let out = common::workbench().args(["study", "--quick", "--out"]).arg(dir.path()).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(expect), "{args:?}: {err}");
        // Part 1 reports each point as it goes ("[ 1] humidity …"): none ran.
        assert!(!err.contains("[ 1]"), "{args:?} ran the study before refusing it: {err}");
        assert!(!dir.path().join("study.csv").exists());
    }
}

/// `--cracks-only` writes only the crack table and the report, so into a folder that holds an
/// earlier full study's sweep it is refused, even with `--force`, before anything runs: the old
/// study.csv and study.png would otherwise sit beside a study.md that no longer describes them.
#[test]
fn the_crack_part_alone_does_not_leave_an_older_sweep_beside_its_report() {
    let dir = tempfile::tempdir().unwrap();
    for stale in ["study.csv", "study.png"] {
        std::fs::write(dir.path().join(stale), "an earlier study's sweep").unwrap();
        for force in [false, true] {
            let mut cmd = common::workbench();
            cmd.args(["study", "--quick", "--cracks-only", "--crack-dx", "2", "--seeds", "1", "--out"]).arg(dir.path());
            if force {
                cmd.arg("--force");
            }
            let out = cmd.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success() && err.contains(stale) && err.contains("--out"), "force {force}: {err}");
            assert!(!err.contains("[cracks]"), "a crack run started before the refusal: {err}");
            let kept = std::fs::read_to_string(dir.path().join(stale)).unwrap();
            assert_eq!(kept, "an earlier study's sweep", "{stale} was changed");
            assert!(!dir.path().join("study.md").exists() && !dir.path().join("cracks.csv").exists());
        }
        std::fs::remove_file(dir.path().join(stale)).unwrap();
    }
}

/// `--cracks-only --set KEY=VALUE`: the crack part alone, its runs under the override. Each
/// row of `cracks.csv` is the run a user gets from the preset with the same keys (equilibria
/// and CG iterations equal, so the override reached the solver), and the override changes it
/// (here the drop cap of docs/model.md §7.10 at dx = 2 mm over a week: more equilibria).
#[test]
fn the_crack_part_runs_alone_and_under_a_set() {
    let dir = tempfile::tempdir().unwrap();
    let cap = "cracks.max_tooth_drop=0.5";
    let out = common::workbench()
        .args(["study", "--quick", "--quiet", "--cracks-only", "--crack-models", "crack_band", "--crack-dx", "2"])
        .args(["--seeds", "1", "--set", cap, "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for absent in ["study.csv", "study.png"] {
        assert!(!dir.path().join(absent).exists(), "--cracks-only wrote {absent}");
    }
    let md = std::fs::read_to_string(dir.path().join("study.md")).unwrap();
    assert!(md.contains(cap) && md.contains("crack part only") && !md.contains("## Humidity"), "{md}");
    let csv = std::fs::read_to_string(dir.path().join("cracks.csv")).unwrap();
    let keys = split(csv.lines().next().unwrap());
    let rows: Vec<BTreeMap<String, String>> =
        csv.lines().skip(1).map(|l| keys.iter().cloned().zip(split(l)).collect::<BTreeMap<_, _>>()).collect();
    assert_eq!(rows.len(), 1, "{csv}");
    let run = |sets: &[&str]| {
        let mut all = vec!["geometry.dx_mm=2", "seed=1", "drying.t_end_days=7"];
        all.extend_from_slice(sets);
        let mut sim = workbench::solver::Simulation::new(common::config("D1", &all)).unwrap();
        while sim.step().unwrap().is_some() {}
        let (c, m) = (sim.counts(), sim.metrics());
        (c.mechanics_solves, c.mechanics_iterations, m.dissipated_energy_j_per_m.unwrap())
    };
    let (capped, uncapped) = (run(&[cap]), run(&[]));
    let row = &rows[0];
    let csv_counts =
        (field(row, "equilibria").parse::<u64>().unwrap(), field(row, "mechanics_iterations").parse().unwrap());
    println!("study row {csv_counts:?}; preset with the cap {capped:?}, without {uncapped:?}");
    assert_eq!(csv_counts, (capped.0, capped.1), "the study's run is not the preset's under {cap}");
    let energy: f64 = field(row, "dissipated_energy_j_per_m").parse().unwrap();
    assert!((energy - capped.2).abs() <= 1e-6, "{energy} against {}", capped.2);
    assert!(capped.0 > uncapped.0, "the cap did not change the run: {capped:?} against {uncapped:?}");
}

fn point(problem: Problem, wall_s: f64, error_pct: f64) -> Point {
    Point {
        problem,
        varied: "dx",
        sets: Vec::new(),
        dx_mm: 1.0,
        particles: 1,
        error_pct,
        surface_or_mean_pct: 0.0,
        centre_pct: None,
        work: 0,
        wall_s,
        converged: true,
        pareto: false,
    }
}

#[test]
fn pareto_front_keeps_only_undominated_points_per_problem() {
    let mut pts = vec![
        point(Problem::Humidity, 1.0, 1.0),
        point(Problem::Humidity, 2.0, 0.5),
        point(Problem::Humidity, 3.0, 0.7), // slower and worse than the second
        point(Problem::Humidity, 0.5, 2.0),
        point(Problem::Stress, 10.0, 10.0), // alone in its problem
    ];
    mark_pareto(&mut pts);
    let marks: Vec<bool> = pts.iter().map(|p| p.pareto).collect();
    assert_eq!(marks, [true, true, false, true, true]);
}
