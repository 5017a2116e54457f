//! The seed's statements about its schemes (its §4.2–4.3, §5.1, abstract and conclusions), each
//! with the test that decides whether this model reproduces it, contradicts it, or cannot tell
//! it from the spread between random structures (docs/model.md §16).

use std::collections::BTreeMap;

use super::records::{Family, Metric, RunRecord};
use super::statistics::{change_interval, difference_interval, mean_interval, Interval};
use super::Physics;

/// What the runs say about a statement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Reproduces,
    Contradicts,
    /// The effect, if any, is within the spread between random structures.
    CannotTell,
    /// The schemes or seeds it needs were not run.
    NotRun,
}

impl Verdict {
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Reproduces => "reproduces",
            Verdict::Contradicts => "contradicts",
            Verdict::CannotTell => "cannot tell",
            Verdict::NotRun => "not run",
        }
    }
}

/// How a statement is tested, always at the 95 % confidence of [`super::statistics`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// The metric's least-squares change over the family's span has the sign (rises or falls).
    Trend { family: Family, metric: Metric, rises: bool },
    /// Scheme `at` has a larger mean than each of `against` (Welch intervals of the differences).
    Peak { family: Family, metric: Metric, at: &'static str, against: [&'static str; 2] },
    /// The largest mean is at an interior scheme and exceeds both ends of the family.
    InteriorPeak { family: Family, metric: Metric },
    /// Scheme `lower` has a smaller mean than `than`.
    Below { family: Family, metric: Metric, lower: &'static str, than: &'static str },
    /// The metric is the same, to `IDENTICAL_TOLERANCE`, across the family at each seed.
    Identical { family: Family, metric: Metric },
    /// The metric, a share, exceeds one half over all runs of the physics.
    Majority { metric: Metric },
    /// The metric is at least one in every run.
    Present { metric: Metric },
}

/// "Identical" humidity: equal to this (absolute) — a few roundings of a sum over particles.
pub const IDENTICAL_TOLERANCE: f64 = 1e-12;

/// One statement of the seed and its test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Statement {
    /// Where the seed says it.
    pub source: &'static str,
    pub says: &'static str,
    pub check: Check,
}

/// The seed's statements, in its order.
pub fn statements() -> Vec<Statement> {
    use Family::*;
    use Metric::*;
    let s = |source, says, check| Statement { source, says, check };
    vec![
        s(
            "§4.2.1",
            "A: moisture spreads more uniformly as Pa grows",
            Check::Trend { family: A, metric: HumidityNonuniformity, rises: false },
        ),
        s(
            "§4.3.1",
            "A: the most cracks at Pa = 30 %",
            Check::Peak { family: A, metric: CrackCount, at: "A3", against: ["A2", "A4"] },
        ),
        s(
            "§4.3.1",
            "A: the longest cracking at Pa = 30 %",
            Check::Peak { family: A, metric: SkeletonMm, at: "A3", against: ["A2", "A4"] },
        ),
        s(
            "§4.3.1",
            "A: the most dominant cracks at Pa = 30 %",
            Check::Peak { family: A, metric: DominantCracks, at: "A3", against: ["A2", "A4"] },
        ),
        s(
            "§4.3.1",
            "A: at Pa = 40 % the dominant cracks are shorter than at 30 %",
            Check::Below { family: A, metric: DominantLengthMm, lower: "A4", than: "A3" },
        ),
        s(
            "§4.2.2",
            "B: larger aggregates make the drying less uniform",
            Check::Trend { family: B, metric: HumidityNonuniformity, rises: true },
        ),
        s(
            "§4.3.2",
            "B: larger aggregates crack more (length)",
            Check::Trend { family: B, metric: SkeletonMm, rises: true },
        ),
        s(
            "§4.3.2",
            "B: larger aggregates crack more (damage)",
            Check::Trend { family: B, metric: DamagedFraction, rises: true },
        ),
        s(
            "§4.3.2",
            "B: larger aggregates crack more (energy)",
            Check::Trend { family: B, metric: DissipatedJPerM, rises: true },
        ),
        s("§4.2.3", "C: the humidity is the same whatever α", Check::Identical { family: C, metric: MeanHumidity }),
        s("§4.3.3", "C: more cracks with larger α", Check::Trend { family: C, metric: CrackCount, rises: true }),
        s("§4.3.3", "C: longer cracking with larger α", Check::Trend { family: C, metric: SkeletonMm, rises: true }),
        s(
            "§4.2.4",
            "D: the disk dries faster with larger Dh",
            Check::Trend { family: D, metric: MeanHumidity, rises: false },
        ),
        s(
            "§4.3.4",
            "D: cracking decreases from D1 to D4",
            Check::Trend { family: D, metric: SkeletonMm, rises: false },
        ),
        s(
            "abstract",
            "D: cracking first increases, then decreases with Dh",
            Check::InteriorPeak { family: D, metric: SkeletonMm },
        ),
        s("§5.1", "a circle of shrinkage cracks along the periphery", Check::Present { metric: SurfaceCracks }),
        s(
            "§5.1",
            "the dominant cracks are connected to the aggregates (their ITZ)",
            Check::Majority { metric: DominantAtItzShare },
        ),
    ]
}

/// A verdict with the numbers behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    pub verdict: Verdict,
    pub evidence: String,
}

fn finding(verdict: Verdict, evidence: String) -> Finding {
    Finding { verdict, evidence }
}

/// The values of a metric over one scheme's runs under one physics.
pub fn scheme_values(records: &[RunRecord], physics: Physics, scheme: &str, metric: Metric) -> Vec<f64> {
    records.iter().filter(|r| r.physics == physics && r.scheme == scheme).filter_map(|r| r.value(metric)).collect()
}

/// The (varied value, metric) pairs of a family's runs under one physics: what its trend is
/// fitted to.
pub fn family_points(records: &[RunRecord], physics: Physics, family: Family, metric: Metric) -> (Vec<f64>, Vec<f64>) {
    records
        .iter()
        .filter(|r| r.physics == physics && r.family() == Some(family))
        .filter_map(|r| Some((r.parameter?, r.value(metric)?)))
        .unzip()
}

/// The family's schemes present under the physics, in name order.
fn family_schemes(records: &[RunRecord], physics: Physics, family: Family) -> Vec<String> {
    let mut names: Vec<String> = records
        .iter()
        .filter(|r| r.physics == physics && r.family() == Some(family))
        .map(|r| r.scheme.clone())
        .collect();
    names.sort();
    names.dedup();
    names
}

/// A signed change to `d` decimals; one that rounds to zero is written +0 whatever the sign of
/// its round-off (sums over runs taken in another order differ in the last bit).
pub fn signed(v: f64, d: usize) -> String {
    let v = if v.abs() < 0.5 * 10f64.powi(-(d as i32)) { 0.0 } else { v };
    format!("{v:+.d$}")
}

/// "change [lo, hi]" (or the change alone) in the metric's display units.
pub fn interval_text(i: &Interval, metric: Metric) -> String {
    let (s, d) = (metric.display_scale(), metric.decimals());
    match i.bounds {
        Some((lo, hi)) => format!("{} [{}, {}]", signed(i.mean * s, d), signed(lo * s, d), signed(hi * s, d)),
        None => signed(i.mean * s, d),
    }
}

/// Judges one statement on the runs of one physics.
pub fn judge(check: &Check, physics: Physics, records: &[RunRecord]) -> Finding {
    let values = |scheme: &str, metric| scheme_values(records, physics, scheme, metric);
    match *check {
        Check::Trend { family, metric, rises } => {
            let (x, y) = family_points(records, physics, family, metric);
            if family_schemes(records, physics, family).len() < 2 {
                return finding(Verdict::NotRun, "needs two schemes of the family or more".into());
            }
            let Some(change) = change_interval(&x, &y) else {
                return finding(Verdict::NotRun, "needs three runs or more".into());
            };
            let evidence = format!("change over the family {} (n = {})", interval_text(&change, metric), change.n);
            match change.sign() {
                Some(up) if up == rises => finding(Verdict::Reproduces, evidence),
                Some(_) => finding(Verdict::Contradicts, evidence),
                None => finding(Verdict::CannotTell, evidence),
            }
        }
        Check::Peak { metric, at, against, .. } => {
            let peak = values(at, metric);
            let diffs: Option<Vec<(&str, Interval)>> =
                against.iter().map(|&o| Some((o, difference_interval(&peak, &values(o, metric))?))).collect();
            let Some(diffs) = diffs else {
                return finding(
                    Verdict::NotRun,
                    format!("needs {at}, {} and {} with two seeds or more", against[0], against[1]),
                );
            };
            let evidence = diffs
                .iter()
                .map(|(o, d)| format!("{at} − {o} {}", interval_text(d, metric)))
                .collect::<Vec<_>>()
                .join("; ");
            if diffs.iter().all(|(_, d)| d.sign() == Some(true)) {
                finding(Verdict::Reproduces, evidence)
            } else if diffs.iter().any(|(_, d)| d.sign() == Some(false)) {
                finding(Verdict::Contradicts, evidence)
            } else {
                finding(Verdict::CannotTell, evidence)
            }
        }
        Check::InteriorPeak { family, metric } => {
            let names = family_schemes(records, physics, family);
            if names.len() < 3 {
                return finding(Verdict::NotRun, "needs three schemes of the family or more".into());
            }
            let means: Vec<f64> =
                names.iter().map(|n| mean_interval(&values(n, metric)).map_or(f64::NAN, |i| i.mean)).collect();
            let top = (0..names.len()).max_by(|&a, &b| means[a].total_cmp(&means[b])).expect("three schemes");
            let peak = values(&names[top], metric);
            let others: Vec<usize> = (0..names.len()).filter(|&k| k != top).collect();
            let interior = top != 0 && top != names.len() - 1;
            // An interior peak must exceed both ends; a peak at an end contradicts only if it
            // exceeds every other scheme.
            let compared: Vec<usize> = if interior { vec![0, names.len() - 1] } else { others };
            let diffs: Option<Vec<(usize, Interval)>> =
                compared.iter().map(|&k| Some((k, difference_interval(&peak, &values(&names[k], metric))?))).collect();
            let Some(diffs) = diffs else {
                return finding(Verdict::NotRun, "needs two seeds or more".into());
            };
            let evidence = format!(
                "largest at {}; {}",
                names[top],
                diffs
                    .iter()
                    .map(|(k, d)| format!("{} − {} {}", names[top], names[*k], interval_text(d, metric)))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
            let all_above = diffs.iter().all(|(_, d)| d.sign() == Some(true));
            match (interior, all_above) {
                (true, true) => finding(Verdict::Reproduces, evidence),
                (false, true) => finding(Verdict::Contradicts, evidence),
                _ => finding(Verdict::CannotTell, evidence),
            }
        }
        Check::Below { metric, lower, than, .. } => {
            let Some(d) = difference_interval(&values(than, metric), &values(lower, metric)) else {
                return finding(Verdict::NotRun, format!("needs {lower} and {than} with two seeds or more"));
            };
            let evidence = format!("{than} − {lower} {}", interval_text(&d, metric));
            match d.sign() {
                Some(true) => finding(Verdict::Reproduces, evidence),
                Some(false) => finding(Verdict::Contradicts, evidence),
                None => finding(Verdict::CannotTell, evidence),
            }
        }
        Check::Identical { family, metric } => {
            let mut by_seed: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
            for r in records.iter().filter(|r| r.physics == physics && r.family() == Some(family)) {
                if let Some(v) = r.value(metric) {
                    by_seed.entry(r.seed).or_default().push(v);
                }
            }
            let spreads: Vec<f64> = by_seed
                .values()
                .filter(|v| v.len() >= 2)
                .map(|v| {
                    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                        - v.iter().copied().fold(f64::INFINITY, f64::min)
                })
                .collect();
            if spreads.is_empty() {
                return finding(Verdict::NotRun, "needs two schemes of the family at the same seed".into());
            }
            let worst = spreads.iter().copied().fold(0.0, f64::max);
            let evidence =
                format!("largest difference across the family at one seed {worst:.1e} ({} seeds)", spreads.len());
            if worst <= IDENTICAL_TOLERANCE {
                finding(Verdict::Reproduces, evidence)
            } else {
                finding(Verdict::Contradicts, evidence)
            }
        }
        Check::Majority { metric } => {
            let v: Vec<f64> = records.iter().filter(|r| r.physics == physics).filter_map(|r| r.value(metric)).collect();
            let Some(i) = mean_interval(&v) else {
                return finding(Verdict::NotRun, "no run has it".into());
            };
            let (s, d) = (metric.display_scale(), metric.decimals());
            let evidence = match i.bounds {
                Some((lo, hi)) => {
                    format!("mean {:.d$} [{:.d$}, {:.d$}] % over {} runs", i.mean * s, lo * s, hi * s, i.n)
                }
                None => format!("{:.d$} % in one run", i.mean * s),
            };
            match i.bounds {
                Some((lo, _)) if lo > 0.5 => finding(Verdict::Reproduces, evidence),
                Some((_, hi)) if hi < 0.5 => finding(Verdict::Contradicts, evidence),
                _ => finding(Verdict::CannotTell, evidence),
            }
        }
        Check::Present { metric } => {
            let v: Vec<f64> = records.iter().filter(|r| r.physics == physics).filter_map(|r| r.value(metric)).collect();
            let with = v.iter().filter(|&&x| x >= 1.0).count();
            let evidence = format!("in {with} of {} runs", v.len());
            if v.is_empty() {
                finding(Verdict::NotRun, "no run has it".into())
            } else if with == v.len() {
                finding(Verdict::Reproduces, evidence)
            } else if with == 0 {
                finding(Verdict::Contradicts, evidence)
            } else {
                finding(Verdict::CannotTell, evidence)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of one family whose `metric` is `value(scheme index, seed)`.
    fn runs(family: &str, metric: Metric, value: impl Fn(usize, u64) -> f64) -> Vec<RunRecord> {
        let mut out = Vec::new();
        for k in 1..=4usize {
            for seed in 1..=4u64 {
                let mut values = vec![None; Metric::ALL.len()];
                values[Metric::ALL.iter().position(|&m| m == metric).unwrap()] = Some(value(k, seed));
                out.push(RunRecord {
                    physics: Physics::Defaults,
                    scheme: format!("{family}{k}"),
                    seed,
                    parameter: Some(k as f64),
                    values,
                });
            }
        }
        out
    }

    /// A small spread between seeds (±0.3), the same for every scheme.
    fn noise(seed: u64) -> f64 {
        [0.3, -0.1, 0.1, -0.3][seed as usize - 1]
    }

    #[test]
    fn a_clear_trend_reproduces_the_opposite_contradicts_and_noise_cannot_tell() {
        let check = |rises| Check::Trend { family: Family::C, metric: Metric::SkeletonMm, rises };
        let rising = runs("C", Metric::SkeletonMm, |k, s| 10.0 * k as f64 + noise(s));
        assert_eq!(judge(&check(true), Physics::Defaults, &rising).verdict, Verdict::Reproduces);
        assert_eq!(judge(&check(false), Physics::Defaults, &rising).verdict, Verdict::Contradicts);
        let flat = runs("C", Metric::SkeletonMm, |_, s| 100.0 + 10.0 * noise(s));
        assert_eq!(judge(&check(true), Physics::Defaults, &flat).verdict, Verdict::CannotTell);
        // Under a physics that was not run.
        assert_eq!(judge(&check(true), Physics::Strength, &rising).verdict, Verdict::NotRun);
    }

    #[test]
    fn a_peak_is_found_where_it_is_and_refuted_where_it_is_not() {
        let at_3 = Check::Peak { family: Family::A, metric: Metric::CrackCount, at: "A3", against: ["A2", "A4"] };
        let peaked = runs("A", Metric::CrackCount, |k, s| [0.0, 5.0, 9.0, 4.0][k - 1] + noise(s));
        assert_eq!(judge(&at_3, Physics::Defaults, &peaked).verdict, Verdict::Reproduces);
        let rising = runs("A", Metric::CrackCount, |k, s| 3.0 * k as f64 + noise(s));
        assert_eq!(judge(&at_3, Physics::Defaults, &rising).verdict, Verdict::Contradicts);
        let interior = Check::InteriorPeak { family: Family::A, metric: Metric::CrackCount };
        assert_eq!(judge(&interior, Physics::Defaults, &peaked).verdict, Verdict::Reproduces);
        assert_eq!(judge(&interior, Physics::Defaults, &rising).verdict, Verdict::Contradicts);
    }

    #[test]
    fn identical_means_identical_and_presence_means_every_run() {
        let same = runs("C", Metric::MeanHumidity, |_, s| 0.5 + 0.01 * s as f64);
        let check = Check::Identical { family: Family::C, metric: Metric::MeanHumidity };
        assert_eq!(judge(&check, Physics::Defaults, &same).verdict, Verdict::Reproduces);
        let drift = runs("C", Metric::MeanHumidity, |k, s| 0.5 + 0.01 * s as f64 + 1e-9 * k as f64);
        assert_eq!(judge(&check, Physics::Defaults, &drift).verdict, Verdict::Contradicts);
        let present = Check::Present { metric: Metric::SurfaceCracks };
        let all = runs("A", Metric::SurfaceCracks, |_, _| 3.0);
        assert_eq!(judge(&present, Physics::Defaults, &all).verdict, Verdict::Reproduces);
        let some = runs("A", Metric::SurfaceCracks, |k, _| (k % 2) as f64);
        assert_eq!(judge(&present, Physics::Defaults, &some).verdict, Verdict::CannotTell);
    }
}
