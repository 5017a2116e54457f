//! What `workbench reproduce` keeps of a run beside its summary (docs/model.md §16): small tiles
//! of the humidity field at chosen days and of the final crack pattern, from which it composes
//! the seed's figures, and how far the humidity departs from a radially symmetric front at each
//! of those days (the seed's "uniformity" of drying).

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::atomic::write_atomically;
use super::picture::{tile, write_png, TileField};
use super::{Observer, RunOutcome};
use crate::solver::units::SECONDS_PER_DAY;
use crate::solver::Simulation;

/// Width of the rings over which the humidity's radial mean is taken (m): a physical length,
/// several particle spacings at every resolution the workbench runs (2 to 0.25 mm), and a
/// twenty-fifth of the disk's radius, so that the drying front's own radial gradient adds
/// little to the spread within a ring.
pub const RING_WIDTH_M: f64 = 2e-3;

/// Which days to keep and where the files go: `<prefix>.humidity.png` (the tiles at the days,
/// left to right), `<prefix>.cracks.png` (the final crack pattern) and `<prefix>.fields.json`.
#[derive(Clone, Debug)]
pub struct SnapshotSpec {
    pub prefix: PathBuf,
    pub days: Vec<f64>,
    /// Side of each square tile (px).
    pub tile_px: usize,
}

impl SnapshotSpec {
    pub fn humidity_png(&self) -> PathBuf {
        with_suffix(&self.prefix, "humidity.png")
    }
    pub fn cracks_png(&self) -> PathBuf {
        with_suffix(&self.prefix, "cracks.png")
    }
    pub fn fields_json(&self) -> PathBuf {
        with_suffix(&self.prefix, "fields.json")
    }
}

/// `<prefix>.<suffix>` beside the prefix (`A1-seed1` + `json` → `A1-seed1.json`).
pub fn with_suffix(prefix: &Path, suffix: &str) -> PathBuf {
    let mut name = prefix.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".");
    name.push(suffix);
    prefix.with_file_name(name)
}

/// `<prefix>.fields.json`: at each kept day, the day actually sampled (the first step at or
/// after it) and the humidity's non-uniformity there.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Fields {
    pub days: Vec<f64>,
    pub sampled_days: Vec<f64>,
    /// RMS departure of the humidity from its mean over the ring of width `RING_WIDTH_M` it lies
    /// in, over all particles (a radially symmetric front gives 0).
    pub humidity_nonuniformity: Vec<f64>,
}

/// The RMS departure of `humidity` from its ring means (rings of `RING_WIDTH_M` about the centre).
pub fn humidity_nonuniformity(sim: &Simulation) -> f64 {
    let p = sim.particles();
    let humidity = sim.humidity();
    let ring = |i: usize| (p.radius_of(i) / RING_WIDTH_M) as usize;
    let rings = (0..p.n_real).map(ring).max().map_or(0, |r| r + 1);
    let (mut sum, mut count) = (vec![0.0; rings], vec![0usize; rings]);
    for i in 0..p.n_real {
        sum[ring(i)] += humidity[i];
        count[ring(i)] += 1;
    }
    let squares: f64 = (0..p.n_real)
        .map(|i| {
            let k = ring(i);
            (humidity[i] - sum[k] / count[k] as f64).powi(2)
        })
        .sum();
    (squares / p.n_real.max(1) as f64).sqrt()
}

/// Takes the tiles and measures as the run passes the days; writes them at the end.
pub struct SnapshotObserver {
    spec: SnapshotSpec,
    fields: Fields,
    tiles: Vec<Vec<u8>>,
}

impl SnapshotObserver {
    pub fn new(spec: SnapshotSpec) -> Self {
        let fields = Fields { days: spec.days.clone(), ..Default::default() };
        SnapshotObserver { spec, fields, tiles: Vec::new() }
    }

    fn take_due(&mut self, sim: &Simulation) {
        let day = sim.time_s() / SECONDS_PER_DAY;
        // A relative slack of 1e-9 so that a step landing on the day by rounding counts.
        while let Some(&due) = self.spec.days.get(self.tiles.len()) {
            if day < due * (1.0 - 1e-9) {
                break;
            }
            self.tiles.push(tile(sim, self.spec.tile_px, TileField::Humidity));
            self.fields.sampled_days.push(day);
            self.fields.humidity_nonuniformity.push(humidity_nonuniformity(sim));
        }
    }
}

impl Observer for SnapshotObserver {
    fn step(&mut self, sim: &Simulation) {
        self.take_due(sim);
    }

    fn finish(&mut self, sim: &Simulation, _outcome: &RunOutcome) -> Result<()> {
        self.take_due(sim);
        let side = self.spec.tile_px;
        // The strip: the tiles taken, left to right (an interrupted run has fewer).
        let width = side * self.tiles.len().max(1);
        let mut strip = vec![255u8; width * side * 3];
        for (k, t) in self.tiles.iter().enumerate() {
            for row in 0..side {
                let to = (row * width + k * side) * 3;
                strip[to..to + side * 3].copy_from_slice(&t[row * side * 3..(row + 1) * side * 3]);
            }
        }
        write_png(&self.spec.humidity_png(), &strip, width, side)?;
        write_png(&self.spec.cracks_png(), &tile(sim, side, TileField::Cracks), side, side)?;
        write_atomically(&self.spec.fields_json(), serde_json::to_string_pretty(&self.fields)?.as_bytes())
    }
}
