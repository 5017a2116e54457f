//! Cell-grid neighbour search into compressed (CSR) neighbour lists.
//!
//! The reference configuration never changes (the mechanics is small-strain and total
//! Lagrangian), so the lists are built once per scene and read by every operator.

use rayon::prelude::*;

/// Neighbours of every particle within a cut-off, self excluded, in ascending index order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// `offsets[i]..offsets[i + 1]` indexes `indices` for particle i.
    pub offsets: Vec<usize>,
    pub indices: Vec<u32>,
}

impl NeighbourList {
    /// All pairs closer than `cutoff` (strictly), found through a uniform grid of cells of
    /// side `cutoff`, so each particle scans its own and the eight surrounding cells.
    pub fn build(x: &[f64], y: &[f64], cutoff: f64) -> Self {
        let n = x.len();
        assert_eq!(n, y.len());
        if n == 0 {
            return NeighbourList { offsets: vec![0], indices: Vec::new() };
        }
        let min_x = x.iter().cloned().fold(f64::INFINITY, f64::min);
        let min_y = y.iter().cloned().fold(f64::INFINITY, f64::min);
        let max_x = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let max_y = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let nx = (((max_x - min_x) / cutoff).floor() as usize) + 1;
        let ny = (((max_y - min_y) / cutoff).floor() as usize) + 1;
        let cell_of = |i: usize| {
            let cx = ((x[i] - min_x) / cutoff).floor() as usize;
            let cy = ((y[i] - min_y) / cutoff).floor() as usize;
            (cx.min(nx - 1), cy.min(ny - 1))
        };

        // Counting sort of particles by cell.
        let mut cell_start = vec![0usize; nx * ny + 1];
        let cells: Vec<(usize, usize)> = (0..n).map(cell_of).collect();
        for &(cx, cy) in &cells {
            cell_start[cy * nx + cx + 1] += 1;
        }
        for c in 0..nx * ny {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut sorted = vec![0u32; n];
        for (i, &(cx, cy)) in cells.iter().enumerate() {
            let c = cy * nx + cx;
            sorted[fill[c]] = i as u32;
            fill[c] += 1;
        }

        let cutoff2 = cutoff * cutoff;
        let per_particle: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let (cx, cy) = cells[i];
                let mut found = Vec::with_capacity(32);
                for gy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    for gx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                        let c = gy * nx + gx;
                        for &j in &sorted[cell_start[c]..cell_start[c + 1]] {
                            let j_us = j as usize;
                            if j_us == i {
                                continue;
                            }
                            let (dx, dy) = (x[i] - x[j_us], y[i] - y[j_us]);
                            if dx * dx + dy * dy < cutoff2 {
                                found.push(j);
                            }
                        }
                    }
                }
                found.sort_unstable();
                found
            })
            .collect();

        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        let mut total = 0;
        for list in &per_particle {
            total += list.len();
            offsets.push(total);
        }
        let mut indices = Vec::with_capacity(total);
        for list in per_particle {
            indices.extend(list);
        }
        NeighbourList { offsets, indices }
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Neighbours of particle i.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::rand_core::{RngCore, SeedableRng};

    /// The grid search finds exactly the pairs a brute-force search finds.
    #[test]
    fn matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 600;
        let u = |rng: &mut rand_chacha::ChaCha8Rng| (rng.next_u32() as f64) / (u32::MAX as f64);
        let x: Vec<f64> = (0..n).map(|_| u(&mut rng) * 3.0 - 1.0).collect();
        let y: Vec<f64> = (0..n).map(|_| u(&mut rng) * 2.0).collect();
        let cutoff = 0.17;
        let list = NeighbourList::build(&x, &y, cutoff);
        for i in 0..n {
            let brute: Vec<u32> = (0..n)
                .filter(|&j| j != i && (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) < cutoff * cutoff)
                .map(|j| j as u32)
                .collect();
            assert_eq!(list.of(i), &brute[..], "particle {i}");
        }
    }
}
