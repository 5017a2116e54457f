//! A two-level preconditioner for the total-Lagrangian equilibrium: block-Jacobi on each
//! particle plus a coarse correction in the space of rigid motions of square blocks of
//! particles (additive two-level Schwarz with a rigid-body coarse space, the cheapest relative
//! of smoothed-aggregation multigrid for elasticity).
//!
//! Jacobi alone needs iterations in proportion to the disk's width in particles (SPEC §6:
//! hundreds to thousands); the coarse space carries the long-wavelength part of the solution,
//! leaving the smoother the part that varies within a block, so the count falls to the order
//! of the block width. The coarse matrix Z^T K Z is found by probing K with the block modes,
//! nine colours at a time (blocks of one colour are far enough apart that their responses do
//! not overlap), and factored as a band matrix (blocks are numbered row by row).

use rayon::prelude::*;

use super::total_lagrangian::TotalLagrangian;
use super::{Materials, Topology};

pub(super) struct Coarse {
    /// Block of each particle.
    block_of: Vec<u32>,
    /// Particles of each block (CSR).
    members_start: Vec<usize>,
    members: Vec<u32>,
    /// Each particle's position relative to its block centre, in spacings.
    local: Vec<[f64; 2]>,
    /// Block grid coordinates, for the colouring.
    cell: Vec<[i64; 2]>,
    /// For each block and colour, the block of that colour in its 3×3 neighbourhood.
    owner: Vec<[Option<u32>; 9]>,
    /// Banded Cholesky factor of Z^T K Z (+ a tiny shift for the global rigid modes).
    factor: Vec<f64>,
    size: usize,
    bandwidth: usize,
}

const MODES: usize = 3;

impl Coarse {
    /// Blocks of `side` × `side` lattice spacings, at least as wide as the reach of K (twice
    /// the kernel support: i couples to j through their common neighbours), so that K of one
    /// block reaches only its 3×3 neighbourhood — which the colouring and the band assume.
    /// (At the default h = 1.3 dx the reach is 5.2 dx; at h = 2 dx it is 8 dx.)
    pub(super) fn new(topo: &Topology, side: usize) -> Self {
        debug_assert_eq!(MODES, 3, "correct() spells out the three rigid modes");
        let support = topo.sep.iter().map(|s| s[0].hypot(s[1])).fold(0.0, f64::max);
        let reach = (2.0 * support / topo.dx - 1e-9).ceil() as usize;
        let h = side.max(reach).max(6) as f64 * topo.dx;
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
        let mut centre = vec![[0.0; 2]; blocks];
        let mut count = vec![0.0; blocks];
        for (i, &b) in block_of.iter().enumerate() {
            centre[b as usize][0] += topo.pos[i][0];
            centre[b as usize][1] += topo.pos[i][1];
            count[b as usize] += 1.0;
        }
        for (c, n) in centre.iter_mut().zip(&count) {
            c[0] /= n;
            c[1] /= n;
        }
        let colour = colour_of;
        let owner: Vec<[Option<u32>; 9]> = cell
            .iter()
            .map(|c| {
                let mut o = [None; 9];
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let k = [c[0] + dx, c[1] + dy];
                        if let Some(&b) = index.get(&k) {
                            o[colour(k)] = Some(b);
                        }
                    }
                }
                o
            })
            .collect();
        let mut members_start = vec![0usize; blocks + 1];
        for &b in &block_of {
            members_start[b as usize + 1] += 1;
        }
        for b in 0..blocks {
            members_start[b + 1] += members_start[b];
        }
        let mut fill = members_start.clone();
        let mut members = vec![0u32; block_of.len()];
        for (i, &b) in block_of.iter().enumerate() {
            members[fill[b as usize]] = i as u32;
            fill[b as usize] += 1;
        }
        let bandwidth = owner
            .iter()
            .enumerate()
            .flat_map(|(b, o)| o.iter().flatten().map(move |&c| (b.abs_diff(c as usize) + 1) * MODES))
            .max()
            .unwrap_or(MODES);
        let local = topo
            .pos
            .iter()
            .zip(&block_of)
            .map(|(p, &b)| [(p[0] - centre[b as usize][0]) / topo.dx, (p[1] - centre[b as usize][1]) / topo.dx])
            .collect();
        Coarse {
            block_of,
            members_start,
            members,
            local,
            cell,
            owner,
            factor: Vec::new(),
            size: blocks * MODES,
            bandwidth,
        }
    }

    /// The value of coarse mode `m` of particle i's block at particle i: translations x, y and
    /// the rotation about the block centre (scaled by 1/dx to keep the modes comparable).
    #[inline]
    fn mode(&self, i: usize, m: usize) -> [f64; 2] {
        match m {
            0 => [1.0, 0.0],
            1 => [0.0, 1.0],
            _ => [-self.local[i][1], self.local[i][0]],
        }
    }

    /// Probes K with the block modes and factors Z^T K Z.
    pub(super) fn assemble(&mut self, topo: &Topology, mat: &Materials, tl: &TotalLagrangian) {
        let n = topo.n;
        let size = self.size;
        let bw = self.bandwidth;
        // Lower band, row-major: a[r * (bw + 1) + (r − c)] for c ∈ [r − bw, r].
        let mut a = vec![0.0; size * (bw + 1)];
        let mut probe = vec![[0.0; 2]; n];
        let mut response = vec![[0.0; 2]; n];
        for colour in 0..9usize {
            let chosen = |b: usize| colour_of(self.cell[b]) == colour;
            for m in 0..MODES {
                for i in 0..n {
                    let b = self.block_of[i] as usize;
                    probe[i] = if chosen(b) { self.mode(i, m) } else { [0.0; 2] };
                }
                tl.apply(topo, mat, &probe, false, true, &mut response);
                // Row (b', m') of column (b, m) is z_{b',m'} · (K z_{b,m}); the response in
                // block b' comes from the one chosen block in its 3×3 neighbourhood.
                for i in 0..n {
                    let r = response[i];
                    if r == [0.0; 2] {
                        continue;
                    }
                    let bi = self.block_of[i] as usize;
                    let Some(b) = self.owner[bi][colour] else { continue };
                    let col = b as usize * MODES + m;
                    for m2 in 0..MODES {
                        let row = bi * MODES + m2;
                        if row < col {
                            continue; // the upper triangle mirrors the lower
                        }
                        let z = self.mode(i, m2);
                        a[row * (bw + 1) + (row - col)] += z[0] * r[0] + z[1] * r[1];
                    }
                }
            }
        }
        // Shift by a trace-relative 1e-9 so the global rigid modes, which lie in the coarse
        // space, do not make the factor singular.
        let trace: f64 = (0..size).map(|r| a[r * (bw + 1)]).sum();
        let shift = 1e-9 * trace / size as f64;
        for r in 0..size {
            a[r * (bw + 1)] += shift;
        }
        self.factor = band_cholesky(a, size, bw);
    }

    /// z += Z (Z^T K Z)⁻¹ Z^T r.
    pub(super) fn correct(&self, r: &[[f64; 2]], z: &mut [[f64; 2]]) {
        let rc: Vec<f64> = (0..self.size / MODES)
            .into_par_iter()
            .with_min_len(16)
            .flat_map_iter(|b| {
                let (mut tx, mut ty, mut rot) = (0.0, 0.0, 0.0);
                for &i in &self.members[self.members_start[b]..self.members_start[b + 1]] {
                    let (ri, l) = (r[i as usize], self.local[i as usize]);
                    tx += ri[0];
                    ty += ri[1];
                    rot += -l[1] * ri[0] + l[0] * ri[1];
                }
                [tx, ty, rot]
            })
            .collect();
        let x = band_solve(&self.factor, self.size, self.bandwidth, rc);
        z.par_iter_mut().with_min_len(1024).zip(self.local.par_iter()).zip(self.block_of.par_iter()).for_each(
            |((zi, l), &b)| {
                let k = b as usize * MODES;
                zi[0] += x[k] - l[1] * x[k + 2];
                zi[1] += x[k + 1] + l[0] * x[k + 2];
            },
        );
    }
}

/// Colour of a block cell in the 3×3 colouring.
fn colour_of(c: [i64; 2]) -> usize {
    (c[0].rem_euclid(3) + 3 * c[1].rem_euclid(3)) as usize
}

/// Banded Cholesky A = L Lᵀ in place (lower band, row-major, bandwidth `bw`).
fn band_cholesky(mut a: Vec<f64>, n: usize, bw: usize) -> Vec<f64> {
    let w = bw + 1;
    for j in 0..n {
        let lo = j.saturating_sub(bw);
        let mut d = a[j * w];
        for k in lo..j {
            let v = a[j * w + (j - k)];
            d -= v * v;
        }
        let d = d.max(f64::MIN_POSITIVE).sqrt();
        a[j * w] = d;
        for i in j + 1..(j + bw + 1).min(n) {
            let lo_i = i.saturating_sub(bw).max(lo);
            let mut s = a[i * w + (i - j)];
            for k in lo_i..j {
                s -= a[i * w + (i - k)] * a[j * w + (j - k)];
            }
            a[i * w + (i - j)] = s / d;
        }
    }
    a
}

fn band_solve(l: &[f64], n: usize, bw: usize, mut b: Vec<f64>) -> Vec<f64> {
    let w = bw + 1;
    for i in 0..n {
        let mut s = b[i];
        for k in i.saturating_sub(bw)..i {
            s -= l[i * w + (i - k)] * b[k];
        }
        b[i] = s / l[i * w];
    }
    // Lᵀ x = y by columns of Lᵀ (rows of L), so the factor is read contiguously.
    for i in (0..n).rev() {
        b[i] /= l[i * w];
        let xi = b[i];
        let row = &l[i * w..(i + 1) * w];
        for k in i.saturating_sub(bw)..i {
            b[k] -= row[i - k] * xi;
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
        let (n, bw) = (40, 3);
        let w = bw + 1;
        let mut a = vec![0.0; n * w];
        let full = |r: usize, c: usize| -> f64 {
            if r == c {
                10.0 + r as f64 * 0.1
            } else if r.abs_diff(c) <= bw {
                -1.0 / (1.0 + r.abs_diff(c) as f64)
            } else {
                0.0
            }
        };
        for r in 0..n {
            for c in r.saturating_sub(bw)..=r {
                a[r * w + (r - c)] = full(r, c);
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let b: Vec<f64> = (0..n).map(|r| (0..n).map(|c| full(r, c) * x[c]).sum()).collect();
        let got = band_solve(&band_cholesky(a, n, bw), n, bw, b);
        for (g, e) in got.iter().zip(&x) {
            assert!((g - e).abs() < 1e-12);
        }
    }
}
