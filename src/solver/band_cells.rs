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
use std::collections::HashMap;

use super::mechanics::{max_principal, Mechanics};

/// Candidates tried around each active centre before it is retired (Bridson 2007): 30 leaves
/// few gaps wider than the spacing.
const CANDIDATES: usize = 30;

/// A particle in no cell (it never fails).
const NO_CELL: u32 = u32::MAX;

/// The cells, and which particles each holds.
pub struct BandCells {
    centres: Vec<[f64; 2]>,
    /// The centre of each cell.
    centre_of: Vec<u32>,
    cell_of: Vec<u32>,
    start: Vec<usize>,
    members: Vec<u32>,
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
    pub fn new(x: &[f64], y: &[f64], group: &[Option<u32>], spacing_m: f64, seed: u64) -> Self {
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
        BandCells { centres, centre_of, cell_of, start, members }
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
    pub fn width_m(&self, c: usize, n: [f64; 2], x: &[f64], y: &[f64], dx: f64) -> f64 {
        let members = self.members(c);
        let (lo, hi) = members.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            let s = x[i as usize] * n[0] + y[i as usize] * n[1];
            (lo.min(s), hi.max(s))
        });
        hi - lo + dx
    }

    /// The centre (m) of cell c.
    pub fn centre(&self, c: usize) -> [f64; 2] {
        self.centres[self.centre_of[c] as usize]
    }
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
}
