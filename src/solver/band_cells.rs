//! Cells that share a crack band's damage (docs/model.md §7.12): a band of a width in mm,
//! not one particle. The scene is cut into the cells of a random tessellation — the Voronoi
//! cells of a Poisson-disc set of centres at least `spacing` apart, drawn in the scene's
//! coordinates from its seed, so the same cells at every dx and every turn of the lattice —
//! and each cell's breakable particles of one phase and stiffness soften as one: they read the
//! cell's mean stress, drop their teeth together, and the band's width is the cell's.

use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use super::mechanics::{max_principal, Mechanics};
use super::neighbours::NeighbourList;

/// Candidates tried around each active centre before it is retired (Bridson 2007): 30 leaves
/// few gaps wider than the spacing.
const CANDIDATES: usize = 30;

/// A particle in no cell (it never fails).
const NO_CELL: u32 = u32::MAX;

/// Two cells touch where two of their particles are lattice neighbours, direct or diagonal
/// (√2 spacings, with room for rounding).
const TOUCH_DX: f64 = 1.5;

/// How a cell sets its band's width h at its first crack (docs/model.md §7.12); a cell cracked
/// through dissipates G_f·A/h, A its area.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellWidth {
    /// The spread of its particles along the crack's normal plus dx: A/h is the cell's mean
    /// chord along the crack, what a straight cut at a random place would cross.
    #[default]
    NormalSpread,
    /// Its area over its share of the crack's length: its extent along the crack less half of
    /// what it shares with each cracked cell it touches along the crack, so that a chain of
    /// cells across a body shares the body's width; the wider cells of a chain that formed
    /// before continue their softening on the wider band's envelope.
    CrackShare,
}

/// Where a crack band's damage lives (docs/model.md §7.1, §7.12).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Band {
    /// Every particle is its own band, dx wide.
    Particle,
    /// The cells of a random tessellation share it.
    Cells(CellBand),
}

/// The cells of §7.12: their size and how each sets its band's width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellBand {
    /// Least distance between two cells' centres (m).
    pub spacing_m: f64,
    /// How each cell sets its band's width at its first crack.
    pub width: CellWidth,
}

impl CellBand {
    /// The widest band a cell can have (every point lies within one spacing of its centre),
    /// checked for a snap-back at setup and the cap on every cell's width.
    pub fn widest_m(&self, dx_m: f64) -> f64 {
        2.0 * self.spacing_m + dx_m
    }
}

/// The cells, and which particles each holds.
pub struct BandCells {
    band: CellBand,
    centres: Vec<[f64; 2]>,
    /// The centre of each cell.
    centre_of: Vec<u32>,
    cell_of: Vec<u32>,
    start: Vec<usize>,
    members: Vec<u32>,
    /// The cells each cell touches (found only for [`CellWidth::CrackShare`], which reads
    /// them), and the mean position of each cell's particles (m).
    touching: Vec<Vec<u32>>,
    centroid: Vec<[f64; 2]>,
}

/// A cell's mean stress read as a crack band reads a particle's: the largest principal stress
/// and its direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellStress {
    pub sigma1_pa: f64,
    pub normal: [f64; 2],
}

/// Centres at least `spacing` apart filling the box (Bridson's Poisson-disc sampling).
fn poisson_disc(lo: [f64; 2], hi: [f64; 2], spacing: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bin = spacing / std::f64::consts::SQRT_2;
    let bins_x = ((hi[0] - lo[0]) / bin).ceil() as usize + 1;
    let bins_y = ((hi[1] - lo[1]) / bin).ceil() as usize + 1;
    let mut grid = vec![u32::MAX; bins_x * bins_y];
    let bin_of = |p: [f64; 2]| (((p[0] - lo[0]) / bin) as usize, ((p[1] - lo[1]) / bin) as usize);
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut active = Vec::new();
    let first = [rng.random_range(lo[0]..hi[0]), rng.random_range(lo[1]..hi[1])];
    let (bx, by) = bin_of(first);
    grid[by * bins_x + bx] = 0;
    points.push(first);
    active.push(0usize);
    while !active.is_empty() {
        let a = rng.random_range(0..active.len());
        let centre = points[active[a]];
        let mut placed = false;
        for _ in 0..CANDIDATES {
            let r = spacing * (1.0 + rng.random::<f64>());
            let t = std::f64::consts::TAU * rng.random::<f64>();
            let p = [centre[0] + r * t.cos(), centre[1] + r * t.sin()];
            if p[0] < lo[0] || p[0] >= hi[0] || p[1] < lo[1] || p[1] >= hi[1] {
                continue;
            }
            let (bx, by) = bin_of(p);
            let clear = (by.saturating_sub(2)..(by + 3).min(bins_y)).all(|gy| {
                (bx.saturating_sub(2)..(bx + 3).min(bins_x)).all(|gx| {
                    let q = grid[gy * bins_x + gx];
                    q == u32::MAX || {
                        let d = [points[q as usize][0] - p[0], points[q as usize][1] - p[1]];
                        d[0] * d[0] + d[1] * d[1] >= spacing * spacing
                    }
                })
            });
            if clear {
                grid[by * bins_x + bx] = points.len() as u32;
                active.push(points.len());
                points.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            active.swap_remove(a);
        }
    }
    points
}

impl BandCells {
    /// The cells of the particles at (`x`, `y`) (m) whose `group` is `Some` (the breakable ones):
    /// each goes to its nearest centre, and a centre's particles of one group make one cell.
    pub fn new(x: &[f64], y: &[f64], group: &[Option<u32>], band: CellBand, dx_m: f64, seed: u64) -> Self {
        let spacing_m = band.spacing_m;
        let n = x.len();
        let pad = 2.0 * spacing_m;
        let lo = [
            x.iter().copied().fold(f64::INFINITY, f64::min) - pad,
            y.iter().copied().fold(f64::INFINITY, f64::min) - pad,
        ];
        let hi = [
            x.iter().copied().fold(f64::NEG_INFINITY, f64::max) + pad,
            y.iter().copied().fold(f64::NEG_INFINITY, f64::max) + pad,
        ];
        let centres = poisson_disc(lo, hi, spacing_m, seed);
        // Bins of twice the spacing: a Poisson-disc set leaves no point of the box farther
        // than the spacing from a centre, so the nearest lies in the 3×3 bins around.
        let bin = 2.0 * spacing_m;
        let mut bins: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
        let key = |p: [f64; 2]| (((p[0] - lo[0]) / bin).floor() as i64, ((p[1] - lo[1]) / bin).floor() as i64);
        for (k, c) in centres.iter().enumerate() {
            bins.entry(key(*c)).or_default().push(k as u32);
        }
        let nearest: Vec<u32> = (0..n)
            .into_par_iter()
            .map(|i| {
                let p = [x[i], y[i]];
                let (bx, by) = key(p);
                let d2 = |k: u32| {
                    let c = centres[k as usize];
                    (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)
                };
                let around = (by - 1..=by + 1)
                    .flat_map(|gy| (bx - 1..=bx + 1).map(move |gx| (gx, gy)))
                    .flat_map(|b| bins.get(&b).map_or(&[][..], |v| &v[..]).iter().copied());
                around.min_by(|&a, &b| d2(a).total_cmp(&d2(b))).unwrap_or_else(|| {
                    (0..centres.len() as u32).min_by(|&a, &b| d2(a).total_cmp(&d2(b))).expect("centres")
                })
            })
            .collect();
        let mut ids: HashMap<(u32, u32), u32> = HashMap::new();
        let mut centre_of = Vec::new();
        let mut cell_of = vec![NO_CELL; n];
        for i in 0..n {
            if let Some(l) = group[i] {
                let next = ids.len() as u32;
                cell_of[i] = *ids.entry((nearest[i], l)).or_insert_with(|| {
                    centre_of.push(nearest[i]);
                    next
                });
            }
        }
        let cells = ids.len();
        let mut count = vec![0usize; cells + 1];
        for &c in &cell_of {
            if c != NO_CELL {
                count[c as usize + 1] += 1;
            }
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let start = count.clone();
        let mut fill = count;
        let mut members = vec![0u32; start[cells]];
        for (i, &c) in cell_of.iter().enumerate() {
            if c != NO_CELL {
                members[fill[c as usize]] = i as u32;
                fill[c as usize] += 1;
            }
        }
        let centroid = (0..cells)
            .map(|c| {
                let m = &members[start[c]..start[c + 1]];
                let sum = m.iter().fold([0.0, 0.0], |s, &i| [s[0] + x[i as usize], s[1] + y[i as usize]]);
                [sum[0] / m.len() as f64, sum[1] / m.len() as f64]
            })
            .collect();
        let touching = match band.width {
            CellWidth::NormalSpread => vec![Vec::new(); cells],
            CellWidth::CrackShare => touching_cells(x, y, &cell_of, cells, TOUCH_DX * dx_m),
        };
        BandCells { band, centres, centre_of, cell_of, start, members, touching, centroid }
    }

    /// Their size and width rule.
    pub fn band(&self) -> CellBand {
        self.band
    }

    /// Cell c's band width (m) across a crack of normal `n` at its first crack (docs/model.md
    /// §7.12), as the width rule says, `cracked` saying which cells have cracked before it:
    /// at most [`CellBand::widest_m`].
    pub fn band_m(&self, c: usize, n: [f64; 2], cracked: impl Fn(usize) -> bool, x: &[f64], y: &[f64], dx: f64) -> f64 {
        match self.band.width {
            CellWidth::NormalSpread => self.width_m(c, n, x, y, dx),
            CellWidth::CrackShare => {
                let widest = self.band.widest_m(dx);
                let share = self.crack_share_m(c, n, cracked, x, y, dx);
                let area = self.area_m2(c, dx);
                if share * widest <= area {
                    widest
                } else {
                    area / share
                }
            }
        }
    }

    /// The lowest and highest projection (m) of cell c's particles on the unit vector `t`.
    fn projections_m(&self, c: usize, t: [f64; 2], x: &[f64], y: &[f64]) -> (f64, f64) {
        self.members(c).iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            let s = x[i as usize] * t[0] + y[i as usize] * t[1];
            (lo.min(s), hi.max(s))
        })
    }

    /// The extent (m) of cell c along the unit vector `t`, each particle standing for its
    /// cell of side dx.
    fn extent_m(&self, c: usize, t: [f64; 2], x: &[f64], y: &[f64], dx: f64) -> (f64, f64) {
        let (lo, hi) = self.projections_m(c, t, x, y);
        (lo - 0.5 * dx, hi + 0.5 * dx)
    }

    /// Cell c's share (m) of the length of a crack of normal `n` through it ([`CellWidth::CrackShare`]):
    /// its extent along the crack less half its overlap, along the crack, with each cell it
    /// touches that `cracked` says has cracked and that lies along the crack rather than
    /// across it (its centroid farther along the crack than across).
    fn crack_share_m(
        &self,
        c: usize,
        n: [f64; 2],
        cracked: impl Fn(usize) -> bool,
        x: &[f64],
        y: &[f64],
        dx: f64,
    ) -> f64 {
        let t = [-n[1], n[0]];
        let (a, b) = self.extent_m(c, t, x, y, dx);
        let shared: f64 = self.touching[c]
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| cracked(j))
            .filter(|&j| {
                let d = [self.centroid[j][0] - self.centroid[c][0], self.centroid[j][1] - self.centroid[c][1]];
                (d[0] * t[0] + d[1] * t[1]).abs() >= (d[0] * n[0] + d[1] * n[1]).abs()
            })
            .map(|j| {
                let (aj, bj) = self.extent_m(j, t, x, y, dx);
                (b.min(bj) - a.max(aj)).max(0.0)
            })
            .sum();
        (b - a) - 0.5 * shared
    }

    /// The cells that cell c touches.
    pub fn touching(&self, c: usize) -> &[u32] {
        &self.touching[c]
    }

    /// The area (m² per m of thickness) of cell c.
    fn area_m2(&self, c: usize, dx: f64) -> f64 {
        self.members(c).len() as f64 * dx * dx
    }

    pub fn cells(&self) -> usize {
        self.start.len() - 1
    }

    /// The cell of particle i.
    pub fn cell_of(&self, i: usize) -> Option<usize> {
        let c = self.cell_of[i];
        (c != NO_CELL).then_some(c as usize)
    }

    pub fn members(&self, c: usize) -> &[u32] {
        &self.members[self.start[c]..self.start[c + 1]]
    }

    /// Each cell's mean in-plane stress [σxx, σyy, σxy] over its members read as σ1 and its
    /// direction (the crack's normal), the members that `carries` says still carry counted only;
    /// with `axial` (σ_zz, generalised plane strain, docs/model.md §6.1) σ1 is the larger of the
    /// in-plane one and the mean σ_zz, as a particle's is.
    fn stresses(&self, stress: &[[f64; 3]], axial: Option<&[f64]>, carries: &[bool]) -> Vec<CellStress> {
        (0..self.cells())
            .into_par_iter()
            .map(|c| {
                let mut sum = [0.0; 3];
                let mut zz = 0.0;
                let mut k = 0usize;
                for &i in self.members(c) {
                    if carries[i as usize] {
                        let s = stress[i as usize];
                        sum = [sum[0] + s[0], sum[1] + s[1], sum[2] + s[2]];
                        zz += axial.map_or(0.0, |a| a[i as usize]);
                        k += 1;
                    }
                }
                if k == 0 {
                    return CellStress { sigma1_pa: f64::NEG_INFINITY, normal: [1.0, 0.0] };
                }
                let mean = sum.map(|v| v / k as f64);
                let [sxx, syy, sxy] = mean;
                let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
                let in_plane = max_principal(mean);
                let sigma1_pa = if axial.is_some() { in_plane.max(zz / k as f64) } else { in_plane };
                CellStress { sigma1_pa, normal: [angle.cos(), angle.sin()] }
            })
            .collect()
    }

    /// [`Self::stresses`] of the mechanics' last solve, σ_zz included under generalised plane
    /// strain, over the particles that still carry.
    pub fn read(&self, m: &Mechanics) -> Vec<CellStress> {
        let axial = m.axial_strain().is_some().then(|| m.stress_zz());
        self.stresses(m.stress(), axial, m.intact())
    }

    /// The width of cell c across its crack (normal `n`): the spread of its members along n
    /// plus one spacing, each particle standing for its cell of side dx (m).
    fn width_m(&self, c: usize, n: [f64; 2], x: &[f64], y: &[f64], dx: f64) -> f64 {
        let (lo, hi) = self.projections_m(c, n, x, y);
        hi - lo + dx
    }

    /// The centre (m) of cell c.
    pub fn centre(&self, c: usize) -> [f64; 2] {
        self.centres[self.centre_of[c] as usize]
    }
}

/// For each of the `cells`, the other cells one of whose particles lies within `reach` (m) of
/// one of its own.
fn touching_cells(x: &[f64], y: &[f64], cell_of: &[u32], cells: usize, reach: f64) -> Vec<Vec<u32>> {
    let near = NeighbourList::build(x, y, reach);
    let mut touching = vec![Vec::new(); cells];
    for (i, &c) in cell_of.iter().enumerate().filter(|&(_, &c)| c != NO_CELL) {
        for &j in near.of(i) {
            let d = cell_of[j as usize];
            if d != NO_CELL && d != c {
                touching[c as usize].push(d);
            }
        }
    }
    for t in &mut touching {
        t.sort_unstable();
        t.dedup();
    }
    touching
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The centres keep their distance and leave no gap wider than it.
    #[test]
    fn the_centres_keep_their_spacing_and_fill_the_box() {
        let spacing = 2.0;
        let points = poisson_disc([0.0, 0.0], [40.0, 40.0], spacing, 3);
        for (a, p) in points.iter().enumerate() {
            for q in &points[a + 1..] {
                assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= spacing);
            }
        }
        for gx in 1..39 {
            for gy in 1..39 {
                let g = [gx as f64, gy as f64];
                let nearest = points.iter().map(|p| (p[0] - g[0]).hypot(p[1] - g[1])).fold(f64::INFINITY, f64::min);
                assert!(nearest <= 1.2 * spacing, "a gap of {nearest} at {g:?}");
            }
        }
    }

    /// Two cells touch exactly where a brute-force search over their particles finds a pair
    /// within reach, and the width rule that reads no neighbours finds none.
    #[test]
    fn cells_touch_where_two_of_their_particles_are_neighbours() {
        let dx = 0.5e-3;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for gy in 0..30 {
            for gx in 0..40 {
                x.push(gx as f64 * dx);
                y.push(gy as f64 * dx);
            }
        }
        // Two groups (a phase boundary down the middle) and a column that never fails.
        let group: Vec<Option<u32>> = x
            .iter()
            .map(|&px| if (px - 10e-3).abs() < 0.1 * dx { None } else { Some(u32::from(px > 10e-3)) })
            .collect();
        let band = CellBand { spacing_m: 2e-3, width: CellWidth::CrackShare };
        let cells = BandCells::new(&x, &y, &group, band, dx, 5);
        let reach = TOUCH_DX * dx;
        for c in 0..cells.cells() {
            let mut brute: Vec<u32> = (0..cells.cells())
                .filter(|&d| d != c)
                .filter(|&d| {
                    cells.members(c).iter().any(|&i| {
                        cells.members(d).iter().any(|&j| {
                            let (i, j) = (i as usize, j as usize);
                            (x[i] - x[j]).hypot(y[i] - y[j]) < reach
                        })
                    })
                })
                .map(|d| d as u32)
                .collect();
            brute.sort_unstable();
            assert_eq!(cells.touching(c), &brute[..], "cell {c}");
        }
        assert!((0..cells.cells()).any(|c| !cells.touching(c).is_empty()));
        let spread = BandCells::new(&x, &y, &group, CellBand { width: CellWidth::NormalSpread, ..band }, dx, 5);
        assert!((0..spread.cells()).all(|c| spread.touching(c).is_empty()));
        assert_eq!(spread.cells(), cells.cells());
    }
}
