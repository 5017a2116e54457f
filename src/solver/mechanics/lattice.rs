//! The lattice form of the total-Lagrangian operator's pair data (docs/model.md §1, §6).
//!
//! The particles sit on a square lattice and the reference configuration never moves, so the
//! geometry of a pair — V_j ∇_i W_ij, x_ij and W_ij — depends only on the lattice offset from i
//! to j: a 2.6·dx support has twenty offsets for 628,000 pairs. What differs between pairs is
//! only whether both ends are present and intact. So instead of streaming 24 bytes per pair
//! from memory in every CG iteration, the operator keeps one small stencil table and works on
//! a padded grid of cells, where the neighbour at offset s of cell c is cell c + offset[s] and
//! a per-cell mask (1 for an intact particle, 0 for a failed particle or an empty cell) says
//! whether the pair carries anything. The per-cell fields the neighbour loops read stay in
//! cache as the loops walk the grid row by row. Under the crack band a pair carries a factor η
//! instead, kept once per pair (η_ij = η_ji) in a table of the forward offsets (docs/model.md
//! §7.2).
//!
//! The per-pair arrays stay: the correction matrices, the preconditioner and the seed's
//! dynamic relaxation are built from them, and they are the reference the tests compare the
//! lattice form with. So that both forms hold the very same numbers, the pair geometry is
//! snapped to the stencil's (one value per offset, the reverse offset exactly negated).

use std::collections::HashMap;

use super::Topology;

/// A padded grid of cells covering the particles, with the stencil of pair offsets.
///
/// Per-cell fields with F components are stored row-blocked: component f of the cell at
/// column x of grid row r is at (r·F + f)·width + x, so that each grid row owns one contiguous
/// block (rows are filled in parallel) and each component of a row is a contiguous run (the
/// stencil sweeps vectorise along it).
pub(super) struct LatticeStencil {
    /// Grid cell (r·width + x) of each particle.
    pub(super) cell_of: Vec<u32>,
    /// Number of grid cells, and cells per grid row.
    pub(super) cells: usize,
    pub(super) width: usize,
    /// Per grid row: the run of particles in it.
    pub(super) rows: Vec<Row>,
    /// Per stencil entry: the lattice offset (x, y) of the neighbour.
    pub(super) offset: Vec<[isize; 2]>,
    /// Per stencil entry: where a per-pair table holds its pair's value (see
    /// [`LatticeStencil::scatter_pair_values`]).
    slot: Vec<PairSlot>,
    /// The forward entries (offset (x, y) with (y, x) > (0, 0)), half of the stencil: a
    /// per-pair table keeps one component per forward entry.
    forward: usize,
    /// Per stencil entry, rounded to f32 as the per-pair arrays are: V ∇W, x_ij, W / r².
    pub(super) grad: Vec<[f64; 2]>,
    pub(super) sep: Vec<[f64; 2]>,
    pub(super) w: Vec<f64>,
    /// Lattice offset and exact (f64) geometry V ∇W, x_ij, W of each stencil entry, and the
    /// entry of every pair (`None`: a pair at the edge of the support that carries nothing).
    exact: Vec<Entry>,
    entry_of_pair: Vec<Option<u32>>,
    /// Whether this CPU runs the sweeps in 256-bit vectors.
    wide: bool,
}

/// Where a symmetric per-pair value of a stencil entry lies in a table of the forward entries:
/// for a forward entry, its own component at the cell; for a reverse one, the component of the
/// forward entry of opposite offset at the neighbour's cell (the pair seen from its other end).
#[derive(Clone, Copy, Debug)]
struct PairSlot {
    component: usize,
    shift: [isize; 2],
}

/// A stencil entry in exact (f64) geometry.
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// Lattice offset (x, y) from i to j.
    offset: [i64; 2],
    /// V_j ∇_i W_ij.
    grad: [f64; 2],
    /// x_j − x_i.
    sep: [f64; 2],
    /// W_ij.
    w: f64,
}

/// The particles of one grid row: `count` consecutive particles from `first`, in the cells
/// from column `x_lo` on.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Row {
    pub(super) x_lo: usize,
    pub(super) first: usize,
    pub(super) count: usize,
}

/// Relative difference (to the largest entry) below which two pairs of the same offset count
/// as the same geometry: a few f64 roundings of the positions, far below an f32 step.
const SAME_GEOMETRY: f64 = 1e-9;

impl LatticeStencil {
    /// The stencil of `topo`, or `None` when the particles are not on one square lattice or
    /// the pairs of one offset differ (then the per-pair operator is used).
    pub(super) fn detect(topo: &Topology) -> Option<Self> {
        let n = topo.n;
        if n == 0 {
            return None;
        }
        let dx = topo.dx;
        // Integer lattice coordinates of every particle.
        let mut coords = Vec::with_capacity(n);
        for p in &topo.pos {
            let l = topo.frame.to_lattice(*p);
            let (fx, fy) = (l[0] / dx, l[1] / dx);
            let (ix, iy) = (fx.round(), fy.round());
            if (fx - ix).abs() > 1e-6 || (fy - iy).abs() > 1e-6 {
                return None;
            }
            coords.push([ix as i64, iy as i64]);
        }
        let g_scale = topo.grad_raw.iter().map(|g| g[0].abs().max(g[1].abs())).fold(0.0, f64::max);
        let w_scale = topo.w.iter().copied().fold(0.0, f64::max);
        // A pair at the very edge of the support (W and ∇W at rounding level, zero in f32)
        // carries nothing in either form; neighbour searches list such pairs for some particles
        // and not for others, so they are left out of the stencil.
        let carries = |p: usize| {
            topo.grad_raw[p][0].abs().max(topo.grad_raw[p][1].abs()) > 1e-30 * g_scale || topo.w[p] > 1e-30 * w_scale
        };
        let mut exact: Vec<Entry> = Vec::new();
        let mut index: HashMap<[i64; 2], u32> = HashMap::new();
        let mut entry_of_pair = vec![None; topo.nbrs.len()];
        for i in 0..n {
            for p in topo.offsets[i]..topo.offsets[i + 1] {
                if !carries(p) {
                    continue;
                }
                let j = topo.nbrs[p] as usize;
                let d = [coords[j][0] - coords[i][0], coords[j][1] - coords[i][1]];
                let e = *index.entry(d).or_insert_with(|| {
                    exact.push(Entry { offset: d, grad: topo.grad_raw[p], sep: topo.sep[p], w: topo.w[p] });
                    exact.len() as u32 - 1
                });
                let Entry { grad: g, sep: s, w, .. } = exact[e as usize];
                let same = (g[0] - topo.grad_raw[p][0]).abs().max((g[1] - topo.grad_raw[p][1]).abs())
                    <= SAME_GEOMETRY * g_scale
                    && (s[0] - topo.sep[p][0]).abs().max((s[1] - topo.sep[p][1]).abs()) <= SAME_GEOMETRY * dx
                    && (w - topo.w[p]).abs() <= SAME_GEOMETRY * w_scale;
                if !same {
                    return None;
                }
                entry_of_pair[p] = Some(e);
            }
        }
        // The reverse offset gets exactly the negated gradient and separation (and the same W).
        for k in 0..exact.len() {
            let Entry { offset: d, grad: g, sep: s, w } = exact[k];
            if (d[1], d[0]) > (0, 0) {
                if let Some(&r) = index.get(&[-d[0], -d[1]]) {
                    exact[r as usize] = Entry { offset: [-d[0], -d[1]], grad: [-g[0], -g[1]], sep: [-s[0], -s[1]], w };
                }
            }
        }
        let reach = exact.iter().map(|e| e.offset[0].abs().max(e.offset[1].abs())).max().unwrap_or(0);
        let lo_x = coords.iter().map(|c| c[0]).min()? - reach;
        let hi_x = coords.iter().map(|c| c[0]).max()? + reach;
        let lo_y = coords.iter().map(|c| c[1]).min()? - reach;
        let hi_y = coords.iter().map(|c| c[1]).max()? + reach;
        let width = (hi_x - lo_x + 1) as usize;
        let cells = width * (hi_y - lo_y + 1) as usize;
        let cell_of: Vec<u32> =
            coords.iter().map(|c| ((c[1] - lo_y) as usize * width + (c[0] - lo_x) as usize) as u32).collect();
        let mut particle_at = vec![u32::MAX; cells];
        for (i, &c) in cell_of.iter().enumerate() {
            if particle_at[c as usize] != u32::MAX {
                return None; // two particles on one lattice point
            }
            particle_at[c as usize] = i as u32;
        }
        // Each grid row must hold one run of consecutively numbered particles (the lattice
        // disk numbers them row by row), so that rows map to slices of the particle arrays.
        let height = cells / width;
        let mut rows = vec![Row::default(); height];
        for (i, &c) in cell_of.iter().enumerate() {
            let (r, x) = (c as usize / width, c as usize % width);
            let row = &mut rows[r];
            if row.count == 0 {
                if i > 0 && (cell_of[i - 1] as usize / width) >= r {
                    return None;
                }
                *row = Row { x_lo: x, first: i, count: 1 };
            } else if row.first + row.count == i && row.x_lo + row.count == x {
                row.count += 1;
            } else {
                return None;
            }
        }
        let offset: Vec<[isize; 2]> = exact.iter().map(|e| [e.offset[0] as isize, e.offset[1] as isize]).collect();
        // A per-pair table's components are the forward entries in stencil order; a reverse
        // entry reads the component of its opposite offset at the neighbour's cell.
        let is_forward = |o: &[isize; 2]| (o[1], o[0]) > (0, 0);
        let forward: Vec<[isize; 2]> = offset.iter().copied().filter(is_forward).collect();
        let component_of = |o: [isize; 2]| forward.iter().position(|f| *f == o);
        let slot: Vec<PairSlot> = offset
            .iter()
            .map(|&o| {
                if is_forward(&o) {
                    component_of(o).map(|c| PairSlot { component: c, shift: [0, 0] })
                } else {
                    component_of([-o[0], -o[1]]).map(|c| PairSlot { component: c, shift: o })
                }
            })
            .collect::<Option<_>>()?;
        // Every particle within the stencil of another must be one of its listed neighbours
        // (else the lists were not the full support): count the occupied stencil cells.
        let occupied = |c: u32, o: &[isize; 2]| {
            let cell = c as isize + o[1] * width as isize + o[0];
            particle_at[cell as usize] != u32::MAX
        };
        let in_stencil: usize = cell_of.iter().map(|&c| offset.iter().filter(|o| occupied(c, o)).count()).sum();
        if in_stencil != entry_of_pair.iter().flatten().count() {
            return None;
        }
        let f = |v: f64| v as f32 as f64;
        Some(LatticeStencil {
            cell_of,
            cells,
            width,
            rows,
            offset,
            forward: forward.len(),
            slot,
            grad: exact.iter().map(|e| [f(e.grad[0]), f(e.grad[1])]).collect(),
            sep: exact.iter().map(|e| [f(e.sep[0]), f(e.sep[1])]).collect(),
            w: exact.iter().map(|e| f(e.w / (e.sep[0] * e.sep[0] + e.sep[1] * e.sep[1]))).collect(),
            exact,
            entry_of_pair,
            wide: wide_vectors(),
        })
    }

    /// Sets the pair geometry of `topo` to the stencil's, so that the per-pair arrays built
    /// from it hold the same numbers as the stencil (the changes are at rounding level; the
    /// pairs at the edge of the support that the stencil leaves out become exact zeros).
    pub(super) fn snap(&self, topo: &mut Topology) {
        for (p, e) in self.entry_of_pair.iter().enumerate() {
            match e {
                Some(e) => {
                    let entry = self.exact[*e as usize];
                    topo.grad_raw[p] = entry.grad;
                    topo.sep[p] = entry.sep;
                    topo.w[p] = entry.w;
                }
                None => {
                    topo.grad_raw[p] = [0.0; 2];
                    topo.w[p] = 0.0;
                }
            }
        }
    }
}

impl LatticeStencil {
    /// Writes `values` (one per pair of `topo`, the same from either end, as the crack band's
    /// η is) into the per-cell table `table` (row-blocked with one component per forward
    /// stencil entry, allocated at first use) for the particles marked in `rows`: each pair is
    /// kept once, at the cell it starts from forward, so the table is half the stencil's size
    /// (it is read twice in every CG iteration, and at 0.5 mm its full form was 6.7 MB, the
    /// largest of the operator's streams). Pairs the stencil leaves out are skipped; entries
    /// towards empty cells stay 0.
    pub(super) fn scatter_pair_values(&self, topo: &Topology, values: &[f64], rows: &[bool], table: &mut Vec<f64>) {
        if table.is_empty() {
            *table = vec![0.0; self.forward * self.cells];
        }
        for (i, _) in rows.iter().enumerate().filter(|(_, &on)| on) {
            let cell = self.cell_of[i] as usize;
            let (r, x) = (cell / self.width, cell % self.width);
            for p in topo.offsets[i]..topo.offsets[i + 1] {
                // A reverse entry is its neighbour's forward one, which the neighbour writes
                // (a touched particle's changed pairs have both ends touched).
                if let Some(PairSlot { component, shift: [0, 0] }) =
                    self.entry_of_pair[p].map(|e| self.slot[e as usize])
                {
                    table[(r * self.forward + component) * self.width + x] = values[p];
                }
            }
        }
    }
}

/// Where the sweeps read a pair's factor, 1 where it carries all, 0 where nothing.
#[derive(Clone, Copy)]
pub(super) enum PairFactors<'a> {
    /// The neighbour cell's mask (the seed's rule: intact or failed).
    Mask(&'a [f64]),
    /// One factor per cell and forward stencil entry (the crack band's η, see
    /// [`LatticeStencil::scatter_pair_values`]).
    PerEntry(&'a [f64]),
}

impl PairFactors<'_> {
    /// The factors of stencil entry `s` along grid row `r`, one per particle of the row.
    #[inline(always)]
    fn row(&self, st: &LatticeStencil, r: usize, s: usize) -> &[f64] {
        let l = st.rows[r].count;
        match *self {
            PairFactors::Mask(mask) => &mask[at(st, 1, r, 0, st.offset[s])..][..l],
            PairFactors::PerEntry(table) => {
                let PairSlot { component, shift } = st.slot[s];
                &table[at(st, st.forward, r, component, shift)..][..l]
            }
        }
    }
}

/// Whether the CPU has AVX2 (checked once per operator; the sweeps are compiled twice).
fn wide_vectors() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl LatticeStencil {
    /// Chooses the sweeps' path: 256-bit vectors where the CPU has them (`true`, the default)
    /// or the scalar code (`false`, which every machine runs; the tests hold one to the other).
    /// Returns whether the vector path is in use.
    pub(super) fn set_vectors(&mut self, on: bool) -> bool {
        self.wide = on && wide_vectors();
        self.wide
    }

    /// Runs `f` compiled for 256-bit vectors where this CPU has them (AVX2, checked when the
    /// stencil was built): `f` and the `#[inline(always)]` row sweeps and tails it calls are
    /// inlined into a function compiled with AVX2, so their loops vectorise four cells wide.
    #[inline(always)]
    pub(super) fn vectorised<R>(&self, f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: the CPU has AVX2 (checked when the stencil was built).
            return unsafe { run_avx2(f) };
        }
        f()
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Start of component f of row r's run in a row-blocked field of `fields` components, shifted
/// by the lattice offset o.
#[inline(always)]
pub(super) fn at(st: &LatticeStencil, fields: usize, r: usize, f: usize, o: [isize; 2]) -> usize {
    let w = st.width as isize;
    let row = st.rows[r];
    ((r as isize + o[1]) * fields as isize * w + f as isize * w + row.x_lo as isize + o[0]) as usize
}

/// Splits the first K·len values of `data` into K consecutive mutable slices of length `len`.
pub(super) fn split_mut<const K: usize>(data: &mut [f64], len: usize) -> [&mut [f64]; K] {
    let mut rest = &mut data[..K * len];
    std::array::from_fn(|_| {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
        rest = tail;
        head
    })
}

// The sweeps walk the stencil in the outer loop and the row's cells in the inner one, whose
// iterations are independent and vectorise. (Keeping blocks of cells' sums in registers
// across the stencil instead was measured: no faster on two threads, 25 % slower on one; so
// was sweeping a row in tiles of 64 cells to keep the neighbour rows in L1: 10–20 % slower.)

/// Pass 1 of the operator along grid row `r`: for each particle of the row, the sums
/// A = Σ_s m_j (u_j − u_i) ⊗ g_s and Aω = Σ_s ω_s m_j (u_j − u_i) ⊗ x_s, into
/// `sums[f·count + k]` (f: A row-major, then Aω), each pair weighted by its factor. `disp`
/// holds u (2 components). Call it inside [`LatticeStencil::vectorised`].
#[inline(always)]
pub(super) fn pair_sums_row(st: &LatticeStencil, r: usize, disp: &[f64], factors: PairFactors, sums: &mut [f64]) {
    let l = st.rows[r].count;
    sums[..8 * l].fill(0.0);
    let [a0, a1, a2, a3, b0, b1, b2, b3] = split_mut::<8>(sums, l);
    let (ux, uy) = (&disp[at(st, 2, r, 0, [0, 0])..][..l], &disp[at(st, 2, r, 1, [0, 0])..][..l]);
    for s in 0..st.offset.len() {
        let o = st.offset[s];
        let (vx, vy) = (&disp[at(st, 2, r, 0, o)..][..l], &disp[at(st, 2, r, 1, o)..][..l]);
        let m = factors.row(st, r, s);
        let ([gx, gy], [sx, sy], w) = (st.grad[s], st.sep[s], st.w[s]);
        for k in 0..l {
            let dx = (vx[k] - ux[k]) * m[k];
            let dy = (vy[k] - uy[k]) * m[k];
            a0[k] += dx * gx;
            a1[k] += dx * gy;
            a2[k] += dy * gx;
            a3[k] += dy * gy;
            let (wdx, wdy) = (w * dx, w * dy);
            b0[k] += wdx * sx;
            b1[k] += wdx * sy;
            b2[k] += wdy * sx;
            b3[k] += wdy * sy;
        }
    }
}

/// Pass 2 along grid row `r`: for each particle k of the row, Σ_s −(T L)_j g_s and the
/// hourglass sum Σ_s ω_s [(c_j + c_k m_j)(u_k − u_j) + c_j H_j x_s], into
/// `sums[f·count + k]` (f: the two force components, then the two hourglass ones), each pair
/// weighted by its factor. `per` holds pass 1's H and T L (8 components), `c_hg` the hourglass
/// factors. Under the mask the factor changes no number: a failed or empty neighbour has
/// c_j = 0 and (H, T L) = 0. Call it inside [`LatticeStencil::vectorised`].
#[inline(always)]
pub(super) fn force_sums_row(
    st: &LatticeStencil,
    r: usize,
    per: &[f64],
    disp: &[f64],
    c_hg: &[f64],
    factors: PairFactors,
    sums: &mut [f64],
) {
    let l = st.rows[r].count;
    sums[..4 * l].fill(0.0);
    let [f0, f1, q0, q1] = split_mut::<4>(sums, l);
    let (ux, uy) = (&disp[at(st, 2, r, 0, [0, 0])..][..l], &disp[at(st, 2, r, 1, [0, 0])..][..l]);
    let ck = &c_hg[at(st, 1, r, 0, [0, 0])..][..l];
    for s in 0..st.offset.len() {
        let o = st.offset[s];
        let field = |f: usize| &per[at(st, 8, r, f, o)..][..l];
        let (h0, h1, h2, h3) = (field(0), field(1), field(2), field(3));
        let (t0, t1, t2, t3) = (field(4), field(5), field(6), field(7));
        let (vx, vy) = (&disp[at(st, 2, r, 0, o)..][..l], &disp[at(st, 2, r, 1, o)..][..l]);
        let (m, cj) = (factors.row(st, r, s), &c_hg[at(st, 1, r, 0, o)..][..l]);
        let ([gx, gy], [sx, sy], w) = (st.grad[s], st.sep[s], st.w[s]);
        for k in 0..l {
            f0[k] -= m[k] * (t0[k] * gx + t1[k] * gy);
            f1[k] -= m[k] * (t2[k] * gx + t3[k] * gy);
            let wm = w * m[k];
            let wc = wm * (cj[k] + ck[k]);
            let wj = wm * cj[k];
            q0[k] += wc * (ux[k] - vx[k]) + wj * (h0[k] * sx + h1[k] * sy);
            q1[k] += wc * (uy[k] - vy[k]) + wj * (h2[k] * sx + h3[k] * sy);
        }
    }
}
