//! A two-level preconditioner for the total-Lagrangian equilibrium: block-Jacobi on each
//! particle plus a coarse correction in the space of rigid motions of square blocks of
//! particles (additive two-level Schwarz with a rigid-body coarse space, the cheapest relative
//! of smoothed-aggregation multigrid for elasticity).
//!
//! Jacobi alone needs iterations in proportion to the disk's width in particles (docs/model.md §6:
//! hundreds to thousands); the coarse space carries the long-wavelength part of the solution,
//! leaving the smoother the part that varies within a block, so the count falls to the order
//! of the block width. The coarse matrix Z^T K Z is found by probing K with the block modes,
//! nine colours at a time (blocks of one colour are far enough apart that their responses do
//! not overlap), and factored as a band matrix (blocks are numbered row by row).

use rayon::prelude::*;

use super::total_lagrangian::TotalLagrangian;
use super::{Materials, Terms, Topology};

pub(super) struct Coarse {
    /// Block of each particle.
    block_of: Vec<u32>,
    /// Part of each particle ([`OUTSIDE`]: in no part, left to block-Jacobi).
    part_of: Vec<u32>,
    /// Particles of each part (CSR).
    members_start: Vec<usize>,
    members: Vec<u32>,
    /// Each particle's position relative to its part's centre, in spacings.
    local: Vec<[f64; 2]>,
    /// Probing colour of each part, and how many colours.
    colour: Vec<u32>,
    colours: usize,
    /// For colour c and block b, at `c * blocks + b`: the part of colour c in b's 3×3
    /// neighbourhood ([`OUTSIDE`] if none).
    probed: Vec<u32>,
    blocks: usize,
    /// Banded Cholesky factor of Z^T K Z (+ a tiny shift for the global rigid modes).
    factor: Vec<f64>,
    size: usize,
    bandwidth: usize,
}

/// The coarse space holds each part's three rigid motions. Adding its three linear (strain)
/// modes was measured on D1 to save about 30 % of the iterations, but the six-mode factor no
/// longer fits in cache and per solve it came out no faster.
const MODES: usize = 3;

/// The coarse factor's shift on its diagonal, relative to the mean diagonal entry. The
/// preconditioner returns the residual's global rigid part 1/shift times larger; on the
/// aligned lattice mirror symmetry cancels that part exactly, on a turned one it is rounding,
/// and at 10⁻⁹ it grew enough to stop CG at a 10⁻⁸ tolerance. At 10⁻⁶ D1 gives the same cracks
/// with 10 more CG iterations out of 23,523 (docs/model.md §6).
const RIGID_SHIFT: f64 = 1e-6;

/// A particle whose secant stiffness factor is below this does not hold its block together
/// (docs/model.md §6): a block is split into the parts its carrying particles connect, so that
/// the two faces of a crack across it move as two bodies in the coarse space. Measured on D1
/// (0.5 mm): 0.5 and 0.8 split alike; 0.1, which keeps the first teeth whole, saved less
/// (16,033 CG iterations against 14,507).
const CARRYING_STIFFNESS: f64 = 0.5;

/// Lattice neighbours along an axis (distance dx, here up to 5 % more) connect a part: a
/// crack one particle wide, however it runs (an 8-connected line), then separates its faces.
const PART_LINK: f64 = 1.05;

/// Parts of a split block smaller than this many particles stay out of the coarse space
/// (block-Jacobi alone): a part of one particle has no rotation.
const MIN_PART: usize = 2;

/// At most this many parts per block, the largest (D1 at 0.5 mm never has more than 4).
const MAX_PARTS: usize = 4;

/// The part of a particle in no part.
const OUTSIDE: u32 = u32::MAX;

impl Coarse {
    /// Blocks of `side` × `side` lattice spacings, at least as wide as the reach of K (twice
    /// the kernel support: i couples to j through their common neighbours), so that K of one
    /// block reaches only its 3×3 neighbourhood — which the colouring and the band assume.
    /// (At the default h = 1.3 dx the reach is 5.2 dx; at h = 2 dx it is 8 dx.)
    /// `min_side` bounds the side from below whatever the reach. Given the particles' stiffness
    /// factors, a block with one below [`CARRYING_STIFFNESS`] is split into the parts its
    /// carrying particles connect; an undamaged block, or every block without them, is one part.
    pub(super) fn new(topo: &Topology, side: usize, min_side: usize, stiffness: Option<&[f64]>) -> Self {
        let support = topo.sep.iter().map(|s| s[0].hypot(s[1])).fold(0.0, f64::max);
        let reach = (2.0 * support / topo.dx - 1e-9).ceil() as usize;
        let h = side.max(reach).max(min_side) as f64 * topo.dx;
        // Blocks numbered row by row of the block grid, so that coupled blocks (3×3
        // neighbourhoods) have nearby numbers and the coarse matrix is banded.
        let key_of = |p: &[f64; 2]| [(p[0] / h).floor() as i64, (p[1] / h).floor() as i64];
        let mut keys: Vec<[i64; 2]> = topo.pos.iter().map(key_of).collect();
        keys.sort_by_key(|k| (k[1], k[0]));
        keys.dedup();
        let index: std::collections::HashMap<[i64; 2], u32> =
            keys.iter().enumerate().map(|(b, &k)| (k, b as u32)).collect();
        let block_of: Vec<u32> = topo.pos.iter().map(|p| index[&key_of(p)]).collect();
        let blocks = keys.len();
        let cell = keys;
        // The blocks of each block's 3×3 neighbourhood (itself included), which K couples.
        let around = |c: [i64; 2], reach: i64| {
            let index = &index;
            (-reach..=reach)
                .flat_map(move |dy| (-reach..=reach).filter_map(move |dx| index.get(&[c[0] + dx, c[1] + dy])))
        };
        let neighbours: Vec<Vec<u32>> = cell.iter().map(|&c| around(c, 1).copied().collect()).collect();
        let (part_of, part_start) = split_blocks(topo, &block_of, blocks, stiffness);
        let parts = part_start[blocks];
        let mut members_start = vec![0usize; parts + 1];
        for &q in part_of.iter().filter(|&&q| q != OUTSIDE) {
            members_start[q as usize + 1] += 1;
        }
        for q in 0..parts {
            members_start[q + 1] += members_start[q];
        }
        let mut fill = members_start.clone();
        let mut members = vec![0u32; members_start[parts]];
        for (i, &q) in part_of.iter().enumerate().filter(|(_, &q)| q != OUTSIDE) {
            members[fill[q as usize]] = i as u32;
            fill[q as usize] += 1;
        }
        let mut centre = vec![[0.0; 2]; parts];
        for (q, c) in centre.iter_mut().enumerate() {
            let m = &members[members_start[q]..members_start[q + 1]];
            for &i in m {
                c[0] += topo.pos[i as usize][0] / m.len() as f64;
                c[1] += topo.pos[i as usize][1] / m.len() as f64;
            }
        }
        // The band: the farthest coarse unknown of a coupled block, below each block's last.
        let starts = &part_start;
        let bandwidth = neighbours
            .iter()
            .enumerate()
            .flat_map(move |(b, o)| {
                let last = starts[b + 1] * MODES;
                o.iter().map(move |&c| last.saturating_sub(starts[c as usize] * MODES))
            })
            .max()
            .unwrap_or(MODES)
            .max(MODES);
        // Colour the parts for probing: two parts of one colour lie in blocks at least three
        // apart, so that no block sees the response of both. Each block's first part takes the
        // block grid's 3×3 colouring; the parts cracks add take the first free colour.
        let mut colour = vec![0u32; parts];
        let mut colours = 0;
        for (b, &c) in cell.iter().enumerate() {
            for (rank, q) in (part_start[b]..part_start[b + 1]).enumerate() {
                colour[q] = if rank == 0 {
                    colour_of(c) as u32
                } else {
                    let taken: Vec<u32> = around(c, 2)
                        .flat_map(|&nb| part_start[nb as usize]..part_start[nb as usize + 1])
                        .filter(|&other| other < q) // the parts coloured so far
                        .map(|other| colour[other])
                        .collect();
                    (BLOCK_COLOURS as u32..).find(|k| !taken.contains(k)).expect("a free colour")
                };
                colours = colours.max(colour[q] as usize + 1);
            }
        }
        // For each colour and block, the part of that colour whose response reaches the block.
        let mut probed = vec![OUTSIDE; colours * blocks];
        for (b, nbs) in neighbours.iter().enumerate() {
            for &nb in nbs {
                for q in part_start[nb as usize]..part_start[nb as usize + 1] {
                    probed[colour[q] as usize * blocks + b] = q as u32;
                }
            }
        }
        let local = topo
            .pos
            .iter()
            .zip(&part_of)
            .map(|(p, &q)| match q {
                OUTSIDE => [0.0; 2],
                _ => [(p[0] - centre[q as usize][0]) / topo.dx, (p[1] - centre[q as usize][1]) / topo.dx],
            })
            .collect();
        Coarse {
            block_of,
            part_of,
            members_start,
            members,
            local,
            colour,
            colours,
            probed,
            blocks,
            factor: Vec::new(),
            size: parts * MODES,
            bandwidth,
        }
    }

    /// The value of coarse mode `m` of particle i's part at particle i: translations x, y and
    /// the rotation about the part's centre (scaled by 1/dx to keep the modes comparable).
    #[inline]
    fn mode(&self, i: usize, m: usize) -> [f64; 2] {
        match m {
            0 => [1.0, 0.0],
            1 => [0.0, 1.0],
            _ => [-self.local[i][1], self.local[i][0]],
        }
    }

    /// Probes K with the part modes and factors Z^T K Z.
    pub(super) fn assemble(&mut self, topo: &Topology, mat: &Materials, tl: &TotalLagrangian) {
        let n = topo.n;
        let size = self.size;
        let bw = self.bandwidth;
        let mut a = vec![0.0; size * (bw + 1)];
        let mut probe = vec![[0.0; 2]; n];
        let mut response = vec![[0.0; 2]; n];
        for colour in 0..self.colours {
            for m in 0..MODES {
                for i in 0..n {
                    let q = self.part_of[i];
                    let probed = q != OUTSIDE && self.colour[q as usize] as usize == colour;
                    probe[i] = if probed { self.mode(i, m) } else { [0.0; 2] };
                }
                tl.apply(topo, mat, &probe, Terms::Stiffness, &mut response);
                // Row (q', m') of column (q, m) is z_{q',m'} · (K z_{q,m}); the response in
                // block b' comes from the one part of this colour in its 3×3 neighbourhood.
                for i in 0..n {
                    let (r, qi) = (response[i], self.part_of[i]);
                    if r == [0.0; 2] || qi == OUTSIDE {
                        continue;
                    }
                    let q = self.probed[colour * self.blocks + self.block_of[i] as usize];
                    if q == OUTSIDE {
                        continue;
                    }
                    let col = q as usize * MODES + m;
                    for m2 in 0..MODES {
                        let row = qi as usize * MODES + m2;
                        if row < col {
                            continue; // the upper triangle mirrors the lower
                        }
                        let z = self.mode(i, m2);
                        a[band_at(bw, row, col)] += z[0] * r[0] + z[1] * r[1];
                    }
                }
            }
        }
        // Shift by a trace-relative `RIGID_SHIFT` so the global rigid modes, which lie in the
        // coarse space, do not make the factor singular.
        let trace: f64 = (0..size).map(|r| a[band_at(bw, r, r)]).sum();
        let shift = RIGID_SHIFT * trace / size.max(1) as f64;
        for r in 0..size {
            a[band_at(bw, r, r)] += shift;
        }
        self.factor = band_cholesky(a, size, bw);
    }

    /// The two-level preconditioner: z = J r + Z (Z^T K Z)⁻¹ Z^T r, with J the block-Jacobi
    /// inverse `jacobi` ([xx, xy, yy] per particle), in one pass over the particles.
    pub(super) fn precondition(&self, jacobi: &[[f64; 3]], r: &[[f64; 2]], z: &mut [[f64; 2]]) {
        // Z^T r, the three rigid modes of `mode` spelled out (this runs every CG iteration).
        let rc: Vec<f64> = (0..self.size / MODES)
            .into_par_iter()
            .with_min_len(16)
            .flat_map_iter(|q| {
                let (mut tx, mut ty, mut rot) = (0.0, 0.0, 0.0);
                for &i in &self.members[self.members_start[q]..self.members_start[q + 1]] {
                    let (ri, l) = (r[i as usize], self.local[i as usize]);
                    tx += ri[0];
                    ty += ri[1];
                    rot += -l[1] * ri[0] + l[0] * ri[1];
                }
                [tx, ty, rot]
            })
            .collect();
        let x = band_solve(&self.factor, self.size, self.bandwidth, rc);
        z.par_iter_mut().with_min_len(1024).enumerate().for_each(|(i, zi)| {
            let (j, ri) = (jacobi[i], r[i]);
            *zi = [j[0] * ri[0] + j[1] * ri[1], j[1] * ri[0] + j[2] * ri[1]];
            let q = self.part_of[i];
            if q != OUTSIDE {
                let (k, l) = (q as usize * MODES, self.local[i]);
                zi[0] += x[k] - l[1] * x[k + 2];
                zi[1] += x[k + 1] + l[0] * x[k + 2];
            }
        });
    }
}

/// The parts of every block: the whole block when all its particles carry, otherwise the
/// connected sets of its carrying particles (linked to lattice neighbours along an axis within
/// the block), each softened particle joined to the part of its nearest carrying neighbour in
/// the block, the parts of at least [`MIN_PART`] particles; at most the [`MAX_PARTS`] largest. Returns each
/// particle's part ([`OUTSIDE`] if none) and each block's first part (parts numbered block by
/// block, largest first).
fn split_blocks(topo: &Topology, block_of: &[u32], blocks: usize, stiffness: Option<&[f64]>) -> (Vec<u32>, Vec<usize>) {
    let carries = |i: usize| stiffness.is_none_or(|s| s[i] >= CARRYING_STIFFNESS);
    let mut members = vec![Vec::new(); blocks];
    for (i, &b) in block_of.iter().enumerate() {
        members[b as usize].push(i);
    }
    let link = PART_LINK * topo.dx;
    let same_block_neighbours = |i: usize| {
        let range = topo.offsets[i]..topo.offsets[i + 1];
        topo.nbrs[range.clone()]
            .iter()
            .zip(&topo.sep[range])
            .map(|(&j, s)| (j as usize, s[0].hypot(s[1])))
            .filter(move |&(j, _)| block_of[j] == block_of[i])
    };
    let mut part_of = vec![OUTSIDE; topo.n];
    let mut part_start = vec![0usize; blocks + 1];
    // Index of each carrying particle's part within its block, as the flood fill finds them.
    let mut label = vec![OUTSIDE; topo.n];
    for (b, block) in members.iter().enumerate() {
        let mut parts: Vec<Vec<usize>> = if block.iter().all(|&i| carries(i)) {
            vec![block.clone()]
        } else {
            let mut found: Vec<Vec<usize>> = Vec::new();
            for &seed in block {
                if !carries(seed) || label[seed] != OUTSIDE {
                    continue;
                }
                label[seed] = found.len() as u32;
                let mut part = vec![seed];
                let mut k = 0;
                while k < part.len() {
                    let i = part[k];
                    k += 1;
                    for (j, distance) in same_block_neighbours(i) {
                        if label[j] == OUTSIDE && carries(j) && distance <= link {
                            label[j] = found.len() as u32;
                            part.push(j);
                        }
                    }
                }
                found.push(part);
            }
            // A softened particle moves with the face it lies nearest: left out of the coarse
            // space, it was measured on D1 to cost more iterations than the split saved.
            for &i in block.iter().filter(|&&i| !carries(i)) {
                let nearest = same_block_neighbours(i)
                    .filter(|&(j, _)| carries(j))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(j, _)| label[j] as usize);
                if let Some(q) = nearest {
                    found[q].push(i);
                }
            }
            found.retain(|p| p.len() >= MIN_PART);
            found
        };
        parts.sort_by_key(|p| std::cmp::Reverse(p.len()));
        parts.truncate(MAX_PARTS);
        part_start[b + 1] = part_start[b] + parts.len();
        for (k, p) in parts.iter().enumerate() {
            for &i in p {
                part_of[i] = (part_start[b] + k) as u32;
            }
        }
    }
    (part_of, part_start)
}

/// Colours of the block grid's 3×3 colouring.
const BLOCK_COLOURS: usize = 9;

/// Colour of a block cell in the 3×3 colouring.
fn colour_of(c: [i64; 2]) -> usize {
    (c[0].rem_euclid(3) + 3 * c[1].rem_euclid(3)) as usize
}

/// Index of entry (r, c), c ∈ [r − bw, r], of a lower band matrix stored row by row with the
/// columns ascending, so that the dot products of the factorisation and the solves run over
/// contiguous, equally ordered slices (and vectorise).
#[inline]
fn band_at(bw: usize, r: usize, c: usize) -> usize {
    r * (bw + 1) + bw + c - r
}

/// Σ a_k b_k in eight independent lanes: strict IEEE order would make the sum one chain of
/// dependent additions, which was most of the coarse solve's time.
#[inline]
fn dot_lanes(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    let mut lanes = [0.0f64; 8];
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            lanes[k] += x[k] * y[k];
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// Banded Cholesky A = L Lᵀ in place (lower band in the [`band_at`] layout, bandwidth `bw`).
fn band_cholesky(mut a: Vec<f64>, n: usize, bw: usize) -> Vec<f64> {
    for j in 0..n {
        let lo = j.saturating_sub(bw);
        let row_j = band_at(bw, j, lo)..band_at(bw, j, j);
        let d = (a[band_at(bw, j, j)] - dot_lanes(&a[row_j.clone()], &a[row_j])).max(f64::MIN_POSITIVE).sqrt();
        a[band_at(bw, j, j)] = d;
        for i in j + 1..(j + bw + 1).min(n) {
            // Columns both rows share, left of j.
            let lo_i = i.saturating_sub(bw).max(lo);
            let s = a[band_at(bw, i, j)]
                - dot_lanes(&a[band_at(bw, i, lo_i)..band_at(bw, i, j)], &a[band_at(bw, j, lo_i)..band_at(bw, j, j)]);
            a[band_at(bw, i, j)] = s / d;
        }
    }
    a
}

fn band_solve(l: &[f64], n: usize, bw: usize, mut b: Vec<f64>) -> Vec<f64> {
    for i in 0..n {
        let lo = i.saturating_sub(bw);
        let s = b[i] - dot_lanes(&l[band_at(bw, i, lo)..band_at(bw, i, i)], &b[lo..i]);
        b[i] = s / l[band_at(bw, i, i)];
    }
    // Lᵀ x = y by columns of Lᵀ (rows of L), so the factor is read contiguously.
    for i in (0..n).rev() {
        b[i] /= l[band_at(bw, i, i)];
        let xi = b[i];
        let lo = i.saturating_sub(bw);
        for (bk, lk) in b[lo..i].iter_mut().zip(&l[band_at(bw, i, lo)..band_at(bw, i, i)]) {
            *bk -= lk * xi;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The banded factor solves a banded SPD system.
    #[test]
    fn band_cholesky_solves() {
        // A narrow band (the lanes' remainder only) and a wide one (full lanes and remainder).
        for (n, bw) in [(40, 3), (300, 37)] {
            let mut a = vec![0.0; n * (bw + 1)];
            let full = |r: usize, c: usize| -> f64 {
                if r == c {
                    10.0 + r as f64 * 0.1
                } else if r.abs_diff(c) <= bw {
                    -0.2 / (1.0 + r.abs_diff(c) as f64)
                } else {
                    0.0
                }
            };
            for r in 0..n {
                for c in r.saturating_sub(bw)..=r {
                    a[band_at(bw, r, c)] = full(r, c);
                }
            }
            let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
            let b: Vec<f64> = (0..n).map(|r| (0..n).map(|c| full(r, c) * x[c]).sum()).collect();
            let got = band_solve(&band_cholesky(a, n, bw), n, bw, b);
            let err = got.iter().zip(&x).map(|(g, e)| (g - e).abs()).fold(0.0, f64::max);
            assert!(err < 1e-12, "n {n} bw {bw}: error {err:.2e}");
        }
    }
}
