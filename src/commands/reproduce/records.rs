//! One finished run of a study as the report reads it: its metrics, taken from the run's own
//! summary and field files (never from memory), and the CSV of them all.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde_json::Value;

use super::{Physics, RunId};
use crate::outputs::snapshots::Fields;

/// The seed's four families of schemes (its Table 2) and the value each varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Family {
    A,
    B,
    C,
    D,
}

impl Family {
    pub const ALL: [Family; 4] = [Family::A, Family::B, Family::C, Family::D];

    /// The family of a scheme name (`B3` → B); `None` for a scene outside Table 2.
    pub fn of(scheme: &str) -> Option<Family> {
        match scheme.chars().next()? {
            'A' => Some(Family::A),
            'B' => Some(Family::B),
            'C' => Some(Family::C),
            'D' => Some(Family::D),
            _ => None,
        }
    }

    pub fn letter(self) -> &'static str {
        match self {
            Family::A => "A",
            Family::B => "B",
            Family::C => "C",
            Family::D => "D",
        }
    }

    /// The preset key the family varies, and how the report names it.
    pub fn parameter(self) -> (&'static str, &'static str) {
        match self {
            Family::A => ("aggregates.pa", "aggregate fraction Pa"),
            Family::B => ("aggregates.d_max_mm", "largest aggregate d_max (mm)"),
            Family::C => ("drying.alpha", "shrinkage coefficient α"),
            Family::D => ("drying.dh_m2_per_s", "diffusivity Dh (m²/s)"),
        }
    }
}

/// The metrics a study compares, each read from a run's files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Metric {
    /// Share of particles with d > 0 (under the strength law: failed).
    DamagedFraction,
    /// Share of particles with d = 1.
    CrackedFraction,
    /// Skeleton length of the counted cracks (mm).
    SkeletonMm,
    CrackCount,
    DominantCracks,
    /// Mean skeleton length of a dominant crack (mm).
    DominantLengthMm,
    WidestCrackUm,
    DissipatedJPerM,
    /// Mean humidity at the end (28 days).
    MeanHumidity,
    /// RMS departure from a radially symmetric humidity at the end (docs/model.md §16).
    HumidityNonuniformity,
    SurfaceCracks,
    /// Share of the surface cracks that run radially.
    RadialSurfaceShare,
    /// Share of the dominant cracks that contain or border ITZ.
    DominantAtItzShare,
    /// Circumference over the number of surface cracks (mm).
    SurfaceSpacingMm,
}

impl Metric {
    pub const ALL: [Metric; 14] = [
        Metric::DamagedFraction,
        Metric::CrackedFraction,
        Metric::SkeletonMm,
        Metric::CrackCount,
        Metric::DominantCracks,
        Metric::DominantLengthMm,
        Metric::WidestCrackUm,
        Metric::DissipatedJPerM,
        Metric::MeanHumidity,
        Metric::HumidityNonuniformity,
        Metric::SurfaceCracks,
        Metric::RadialSurfaceShare,
        Metric::DominantAtItzShare,
        Metric::SurfaceSpacingMm,
    ];

    /// The CSV column.
    pub fn name(self) -> &'static str {
        match self {
            Metric::DamagedFraction => "damaged_fraction",
            Metric::CrackedFraction => "cracked_fraction",
            Metric::SkeletonMm => "crack_length_mm",
            Metric::CrackCount => "crack_count",
            Metric::DominantCracks => "dominant_cracks",
            Metric::DominantLengthMm => "dominant_length_mm",
            Metric::WidestCrackUm => "crack_width_max_um",
            Metric::DissipatedJPerM => "dissipated_energy_j_per_m",
            Metric::MeanHumidity => "mean_humidity",
            Metric::HumidityNonuniformity => "humidity_nonuniformity",
            Metric::SurfaceCracks => "surface_cracks",
            Metric::RadialSurfaceShare => "radial_surface_share",
            Metric::DominantAtItzShare => "dominant_at_itz_share",
            Metric::SurfaceSpacingMm => "surface_crack_spacing_mm",
        }
    }

    /// How the report heads it.
    pub fn label(self) -> &'static str {
        match self {
            Metric::DamagedFraction => "damaged (%)",
            Metric::CrackedFraction => "cracked through (%)",
            Metric::SkeletonMm => "crack length (mm)",
            Metric::CrackCount => "cracks",
            Metric::DominantCracks => "dominant cracks",
            Metric::DominantLengthMm => "dominant crack length (mm)",
            Metric::WidestCrackUm => "widest crack (µm)",
            Metric::DissipatedJPerM => "dissipated (J/m)",
            Metric::MeanHumidity => "mean humidity, day 28",
            Metric::HumidityNonuniformity => "humidity non-uniformity",
            Metric::SurfaceCracks => "surface cracks",
            Metric::RadialSurfaceShare => "radial surface cracks (%)",
            Metric::DominantAtItzShare => "dominant cracks at an ITZ (%)",
            Metric::SurfaceSpacingMm => "surface crack spacing (mm)",
        }
    }

    /// Factor from the stored value to the one the report prints (fractions as %).
    pub fn display_scale(self) -> f64 {
        match self {
            Metric::DamagedFraction
            | Metric::CrackedFraction
            | Metric::RadialSurfaceShare
            | Metric::DominantAtItzShare => 100.0,
            _ => 1.0,
        }
    }

    /// Decimals the report prints.
    pub fn decimals(self) -> usize {
        match self {
            Metric::MeanHumidity | Metric::HumidityNonuniformity | Metric::DissipatedJPerM => 4,
            Metric::CrackCount | Metric::DominantCracks | Metric::SurfaceCracks => 1,
            Metric::SkeletonMm | Metric::SurfaceSpacingMm | Metric::DominantLengthMm => 0,
            _ => 2,
        }
    }
}

/// One finished run's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    pub physics: Physics,
    pub scheme: String,
    pub seed: u64,
    /// The value the scheme's family varies (`None` outside Table 2).
    pub parameter: Option<f64>,
    /// By [`Metric::ALL`]; `None` where the run does not have it (no dominant crack, say).
    pub values: Vec<Option<f64>>,
}

impl RunRecord {
    pub fn value(&self, metric: Metric) -> Option<f64> {
        self.values[Metric::ALL.iter().position(|&m| m == metric).expect("every metric is in ALL")]
    }

    pub fn family(&self) -> Option<Family> {
        Family::of(&self.scheme)
    }

    /// Reads the run's summary and field files.
    pub fn read(run: &RunId, out_dir: &Path) -> Result<RunRecord> {
        let path = run.summary(out_dir);
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let doc: Value = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
        let fields_path = run.snapshots(out_dir).fields_json();
        let fields: Fields = serde_json::from_str(
            &std::fs::read_to_string(&fields_path).with_context(|| format!("cannot read {}", fields_path.display()))?,
        )
        .with_context(|| format!("{}: not a field file", fields_path.display()))?;
        let last = doc["steps"].as_array().and_then(|s| s.last()).cloned().unwrap_or(Value::Null);
        let shape = &doc["crack_shape"];
        let diameter_mm = doc["parameters"]["geometry.diameter_mm"].as_f64();
        let parameter = Family::of(&run.scheme).and_then(|f| doc["parameters"][f.parameter().0].as_f64());
        let ratio = |num: Option<f64>, den: Option<f64>| match (num, den) {
            (Some(n), Some(d)) if d > 0.0 => Some(n / d),
            _ => None,
        };
        let surface = shape["surface_cracks"].as_f64();
        let dominant = shape["dominant_cracks"].as_f64();
        let values = Metric::ALL
            .iter()
            .map(|m| match m {
                // The strength law reports its failed share; that is its damage.
                Metric::DamagedFraction => last["damaged_fraction"].as_f64().or(last["failed_fraction"].as_f64()),
                Metric::CrackedFraction => last["cracked_fraction"].as_f64().or(last["failed_fraction"].as_f64()),
                Metric::SkeletonMm => last["crack_length_mm"].as_f64(),
                Metric::CrackCount => last["crack_count"].as_f64(),
                Metric::DominantCracks => last["dominant_cracks"].as_f64(),
                Metric::DominantLengthMm => ratio(shape["dominant_skeleton_mm"].as_f64(), dominant),
                Metric::WidestCrackUm => last["crack_width_max_um"].as_f64(),
                Metric::DissipatedJPerM => last["dissipated_energy_j_per_m"].as_f64(),
                Metric::MeanHumidity => last["mean_humidity"].as_f64(),
                Metric::HumidityNonuniformity => fields.humidity_nonuniformity.last().copied(),
                Metric::SurfaceCracks => surface,
                Metric::RadialSurfaceShare => ratio(shape["radial_surface_cracks"].as_f64(), surface),
                Metric::DominantAtItzShare => ratio(shape["dominant_touching_itz"].as_f64(), dominant),
                Metric::SurfaceSpacingMm => ratio(diameter_mm.map(|d| std::f64::consts::PI * d), surface),
            })
            .collect();
        Ok(RunRecord { physics: run.physics, scheme: run.scheme.clone(), seed: run.seed, parameter, values })
    }
}

/// Every run's metrics, one row each; values in full precision (they read back exactly), empty
/// where a run does not have one.
pub fn csv(records: &[RunRecord]) -> String {
    let mut out = String::from("physics,scheme,seed,parameter");
    for m in Metric::ALL {
        out.push(',');
        out.push_str(m.name());
    }
    out.push('\n');
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:?}"));
    for r in records {
        let _ = write!(out, "{},{},{},{}", r.physics.name(), r.scheme, r.seed, cell(r.parameter));
        for v in &r.values {
            let _ = write!(out, ",{}", cell(*v));
        }
        out.push('\n');
    }
    out
}
