//! The study's report: per scheme the mean, spread and 95 % interval of each metric; per family
//! the fitted change over its span; the seed's statements with their verdicts under each
//! physics. Built from the runs' records only, and free of wall times, so that a resumed study
//! writes the same report as an unbroken one.

use std::fmt::Write as _;

use super::records::{Family, Metric, RunRecord};
use super::statistics::{change_interval, mean_interval, Interval};
use super::verdicts::{family_points, interval_text, judge, scheme_values, statements, Check, Finding, Statement};
use super::{Physics, Plan};

/// The per-scheme table's metrics: the crack metrics and the humidity.
pub const SCHEME_METRICS: [Metric; 8] = [
    Metric::DamagedFraction,
    Metric::CrackedFraction,
    Metric::SkeletonMm,
    Metric::DominantCracks,
    Metric::WidestCrackUm,
    Metric::DissipatedJPerM,
    Metric::MeanHumidity,
    Metric::HumidityNonuniformity,
];
/// The seed's §5.1 measures.
pub const SURFACE_METRICS: [Metric; 5] = [
    Metric::SurfaceCracks,
    Metric::RadialSurfaceShare,
    Metric::SurfaceSpacingMm,
    Metric::DominantAtItzShare,
    Metric::DominantLengthMm,
];
/// The family trend table's metrics.
pub const TREND_METRICS: [Metric; 6] = [
    Metric::DamagedFraction,
    Metric::SkeletonMm,
    Metric::DominantCracks,
    Metric::DissipatedJPerM,
    Metric::MeanHumidity,
    Metric::HumidityNonuniformity,
];

/// One scheme under one physics: the statistics of each metric over its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeStats {
    pub physics: Physics,
    pub scheme: String,
    /// Runs it rests on.
    pub runs: usize,
    /// By [`Metric::ALL`].
    pub stats: Vec<Option<Interval>>,
}

impl SchemeStats {
    pub fn stat(&self, metric: Metric) -> Option<Interval> {
        self.stats[Metric::ALL.iter().position(|&m| m == metric).expect("in ALL")]
    }
}

/// What the report says.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    pub plan: Plan,
    pub runs: usize,
    pub schemes: Vec<SchemeStats>,
    /// (physics, family, metric, fitted change over the family's span).
    pub trends: Vec<(Physics, Family, Metric, Option<Interval>)>,
    /// Each statement with its finding under each physics of the plan.
    pub findings: Vec<(Statement, Vec<Finding>)>,
}

impl Study {
    pub fn of(plan: &Plan, records: &[RunRecord]) -> Study {
        let mut schemes = Vec::new();
        for &physics in &plan.physics {
            for scheme in &plan.schemes {
                let runs = records.iter().filter(|r| r.physics == physics && &r.scheme == scheme).count();
                let stats =
                    Metric::ALL.iter().map(|&m| mean_interval(&scheme_values(records, physics, scheme, m))).collect();
                schemes.push(SchemeStats { physics, scheme: scheme.clone(), runs, stats });
            }
        }
        let mut trends = Vec::new();
        for &physics in &plan.physics {
            for family in Family::ALL {
                for metric in TREND_METRICS {
                    let (x, y) = family_points(records, physics, family, metric);
                    trends.push((physics, family, metric, change_interval(&x, &y)));
                }
            }
        }
        let findings = statements()
            .into_iter()
            .map(|s| {
                let f = plan.physics.iter().map(|&p| judge(&s.check, p, records)).collect();
                (s, f)
            })
            .collect();
        Study { plan: plan.clone(), runs: records.len(), schemes, trends, findings }
    }
}

/// "mean ± sd [lo, hi]" in the metric's display units; "—" when no run has it.
pub fn cell(i: Option<Interval>, metric: Metric) -> String {
    let (s, d) = (metric.display_scale(), metric.decimals());
    match i {
        None => "—".into(),
        Some(Interval { mean, bounds: None, .. }) => format!("{:.d$}", mean * s),
        Some(Interval { mean, sd, bounds: Some((lo, hi)), .. }) => {
            format!("{:.d$} ± {:.d$} [{:.d$}, {:.d$}]", mean * s, sd * s, lo * s, hi * s)
        }
    }
}

fn test_description(check: &Check) -> String {
    match check {
        Check::Trend { metric, .. } => format!("{}: least-squares change over the family", metric.label()),
        Check::Peak { metric, .. } => format!("{}: Welch differences of the means", metric.label()),
        Check::InteriorPeak { metric, .. } => format!("{}: the largest mean against the ends (Welch)", metric.label()),
        Check::Below { metric, .. } => format!("{}: Welch difference of the means", metric.label()),
        Check::Identical { metric, .. } => format!("{}: equal at each seed", metric.label()),
        Check::Majority { metric } => format!("{}: interval of the mean above 50 %", metric.label()),
        Check::Present { metric } => format!("{}: at least one in every run", metric.label()),
    }
}

/// The report as markdown. `missing`: runs of the plan that did not finish.
pub fn markdown(study: &Study, missing: usize) -> String {
    let plan = &study.plan;
    let mut md = String::new();
    let _ = writeln!(md, "# Against the seed: {} runs\n", study.runs);
    let _ = writeln!(
        md,
        "Schemes {}; seeds {}; physics: {}; settings: {}. Intervals are 95 % (Student t over the seeds of a \
         scheme; Welch for a difference of two schemes; least-squares slope on n − 2 degrees of freedom for a \
         family, given as the fitted change over the family's span). Each number rests on the runs counted in \
         its row (n). docs/model.md §16 says how each statement is tested.\n",
        plan.schemes.join(", "),
        plan.seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", "),
        plan.physics.iter().map(|p| p.describe()).collect::<Vec<_>>().join("; "),
        plan.settings().unwrap_or_else(|| "the presets' own".to_string())
    );
    if missing > 0 {
        let _ = writeln!(md, "**{missing} runs of the plan have not finished**; the numbers rest on the others.\n");
    }
    let _ = writeln!(md, "## The seed's statements\n");
    let _ = write!(md, "| where | the seed says | tested by |");
    for p in &plan.physics {
        let _ = write!(md, " {} |", p.name());
    }
    let _ = write!(md, "\n|---|---|---|");
    for _ in &plan.physics {
        md.push_str("---|");
    }
    md.push('\n');
    for (statement, findings) in &study.findings {
        let _ = write!(md, "| {} | {} | {} |", statement.source, statement.says, test_description(&statement.check));
        for f in findings {
            let _ = write!(md, " **{}**: {} |", f.verdict.word(), f.evidence);
        }
        md.push('\n');
    }
    for &physics in &plan.physics {
        let _ = writeln!(md, "\n## Per scheme: {}\n", physics.describe());
        table(&mut md, study, physics, &SCHEME_METRICS);
        let _ = writeln!(md, "\n### Surface and dominant cracks (seed §5.1): {}\n", physics.name());
        table(&mut md, study, physics, &SURFACE_METRICS);
        let _ = writeln!(md, "\n### Fitted change over each family: {}\n", physics.name());
        header(&mut md, &["family", "varies"], &TREND_METRICS);
        for family in Family::ALL {
            let rows: Vec<_> = study.trends.iter().filter(|t| t.0 == physics && t.1 == family).collect();
            if rows.iter().all(|t| t.3.is_none()) {
                continue;
            }
            let _ = write!(md, "| {} | {} |", family.letter(), family.parameter().1);
            for (_, _, metric, change) in rows {
                let text = match change {
                    Some(i @ Interval { bounds: Some(_), .. }) => interval_text(i, *metric),
                    _ => "—".into(),
                };
                let _ = write!(md, " {text} |");
            }
            md.push('\n');
        }
    }
    md.push_str(
        "\n## The D family under a held surface\n\nWith the surface held at the environment's humidity and a \
         constant diffusivity, the humidity depends on position and D·t only, and the mechanics (quasi-static, \
         no creep or ageing) on the humidity's history only: scheme D_k at 28 days is the baseline D2 at \
         28·D_k/D_2 days (14, 28, 42 and 56 days for D1–D4; `tests/reproduce.rs` checks it). Under these \
         defaults the D family is one drying history seen at four ages, and its cracking can only grow from D1 \
         to D4: a decrease, as the seed's §4.3.4 reports, needs physics in which time itself acts (creep, \
         ageing, a surface exchange whose Biot number changes with Dh).\n",
    );
    md
}

/// A table's head: the leading columns, then one right-aligned column per metric.
fn header(md: &mut String, leading: &[&str], metrics: &[Metric]) {
    md.push('|');
    for c in leading {
        let _ = write!(md, " {c} |");
    }
    for m in metrics {
        let _ = write!(md, " {} |", m.label());
    }
    md.push_str("\n|");
    md.push_str(&"---|".repeat(leading.len()));
    md.push_str(&"---:|".repeat(metrics.len()));
    md.push('\n');
}

fn table(md: &mut String, study: &Study, physics: Physics, metrics: &[Metric]) {
    header(md, &["scheme", "n"], metrics);
    for row in study.schemes.iter().filter(|s| s.physics == physics) {
        let _ = write!(md, "| {} | {} |", row.scheme, row.runs);
        for &m in metrics {
            let _ = write!(md, " {} |", cell(row.stat(m), m));
        }
        md.push('\n');
    }
}
