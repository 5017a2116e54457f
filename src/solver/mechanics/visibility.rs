//! Which pairs a crack separates (docs/model.md §7.2): the visibility criterion of
//! Belytschko et al. (EFG, 1996) on the particle lattice.
//!
//! A pair (i, j) interacts through the material between its particles. Each particle stands for
//! the square cell of side dx around it; a pair "crosses" particle k when the segment from x_i to
//! x_j meets k's cell (corners included, so that a diagonal chain of cracked particles also cuts
//! the diagonal pairs between them). Under the crack-band model a pair passes the weakest
//! stiffness it meets: η_ij = min(s_i, s_j, s_k over the crossed k), so a fully cracked particle
//! (s = 0) cuts every pair through it and a crack one particle wide carries nothing across it.

use super::Topology;

/// Cells a segment must come within of a cell's edge to count as meeting it, in spacings (the
/// lattice's corners are met exactly; this absorbs rounding).
const TOUCH: f64 = 1e-9;

/// Per pair of the topology, the particles whose cells its segment crosses (CSR by pair).
pub(super) struct Visibility {
    offsets: Vec<u32>,
    crossed: Vec<u32>,
}

impl Visibility {
    /// The crossed particles of every pair, found among the neighbours of the pair's first end
    /// (a crossed cell lies on the segment, so within the pair's reach of both ends).
    pub(super) fn new(topo: &Topology) -> Self {
        let mut offsets = Vec::with_capacity(topo.nbrs.len() + 1);
        offsets.push(0u32);
        let mut crossed = Vec::new();
        let half = 0.5 * topo.dx;
        for i in 0..topo.n {
            let xi = topo.pos[i];
            for p in topo.offsets[i]..topo.offsets[i + 1] {
                let j = topo.nbrs[p] as usize;
                // The cells are the lattice's squares: test in its axes.
                let b = topo.frame.to_lattice(topo.sep[p]);
                for &k in topo.neighbours(i) {
                    let k = k as usize;
                    if k == j {
                        continue;
                    }
                    let c = topo.frame.to_lattice([topo.pos[k][0] - xi[0], topo.pos[k][1] - xi[1]]);
                    if segment_meets_square(b, c, half) {
                        crossed.push(k as u32);
                    }
                }
                offsets.push(crossed.len() as u32);
            }
        }
        Visibility { offsets, crossed }
    }

    /// The particles pair `p` crosses.
    pub(super) fn crossed(&self, p: usize) -> &[u32] {
        &self.crossed[self.offsets[p] as usize..self.offsets[p + 1] as usize]
    }

    /// η of pair `p` from i to j under the stiffness factors `s` (0 for a cracked particle):
    /// the square of the weakest s on the segment. A damaged particle's own pairs all carry the
    /// same η, so its corrected gradient is renormalised and it still carries s·C ε; its
    /// neighbours' pairs across it pass only s² of the opening, so they do not feel it
    /// (with η = s they took as much stress from the opening as the band carried, and the band
    /// spread to them).
    #[inline]
    pub(super) fn factor(&self, p: usize, i: usize, j: usize, s: &[f64]) -> f64 {
        let weakest = self.crossed(p).iter().fold(s[i].min(s[j]), |m, &k| m.min(s[k as usize]));
        weakest * weakest
    }
}

/// Whether the segment from the origin to `b` meets the closed square of half-side `half`
/// centred at `c` (slab test).
fn segment_meets_square(b: [f64; 2], c: [f64; 2], half: f64) -> bool {
    let tol = TOUCH * half;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for a in 0..2 {
        let (min, max) = (c[a] - half - tol, c[a] + half + tol);
        if b[a].abs() < tol {
            if 0.0 < min || 0.0 > max {
                return false;
            }
        } else {
            let (t0, t1) = (min / b[a], max / b[a]);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
    }
    lo <= hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossed_cells_of_the_lattice_offsets() {
        let h = 0.5;
        // Straight through the neighbour's centre.
        assert!(segment_meets_square([2.0, 0.0], [1.0, 0.0], h));
        // The knight's move crosses both cells beside its midpoint.
        assert!(segment_meets_square([2.0, 1.0], [1.0, 0.0], h));
        assert!(segment_meets_square([2.0, 1.0], [1.0, 1.0], h));
        assert!(!segment_meets_square([2.0, 1.0], [0.0, 1.0], h));
        // The diagonal touches the two cells at its midpoint's corner.
        assert!(segment_meets_square([1.0, 1.0], [1.0, 0.0], h));
        assert!(segment_meets_square([1.0, 1.0], [0.0, 1.0], h));
        // A direct neighbour crosses nothing to its side.
        assert!(!segment_meets_square([1.0, 0.0], [0.0, 1.0], h));
        assert!(!segment_meets_square([1.0, 0.0], [1.0, 1.0], h));
    }
}
