//! The total-Lagrangian SPH operator (docs/model.md §6): corrected kernel gradients, the elastic energy
//! Π = Σ V_i ψ(ε_i) and an hourglass penalty, applied matrix-free.
//!
//! With H_i = Σ_j (u_j − u_i) ⊗ L_i V_j ∇_i W_ij (L_i the inverse moment matrix, so H is exact
//! for linear fields) and δ_ij = u_j − u_i − H_i x_ij (the part of a pair's relative motion the
//! gradient does not explain), the energy
//!
//!   Π(u) = Σ_i V_i [½ ε_i : C_i : ε_i + σ_s,i tr ε_i] + ½ Σ_i Σ_j w_ij |δ_ij|²
//!
//! is quadratic, invariant under rigid motion, and its gradient is the internal force. So the
//! equilibrium K u = f_s is a symmetric positive semi-definite system (null space: the rigid
//! modes) that conjugate gradients solve. Free shrinkage u = −(1+ν)αΔh x has H exact, δ = 0 and
//! σ = 0, hence is reproduced exactly.
//!
//! Two forms of the same operator: on the lattice (the default, [`super::lattice`]) the pair
//! geometry comes from one stencil table and sweeps of a padded grid; otherwise the hot loop
//! reads per pair a neighbour index and 20 bytes of f32 geometry (V_j ∇_i W_ij, x_ij,
//! W_ij / r_ij²). Everything per particle is f64. Because the reverse pair has the negated
//! gradient and separation (uniform volumes), the force pass needs no reverse index.

use rayon::prelude::*;

use super::lattice::{self, LatticeStencil};
use super::support::Support;
use super::visibility::Visibility;
use super::{InterfaceStrain, Materials, Terms, Topology};
use crate::solver::linalg::CHUNK;

/// Smallest eigenvalue of the (symmetrised) moment matrix Σ V_j ∇_i W_ij ⊗ x_ij below which a
/// particle counts as detached: it is ≈ I on a full stencil and ≈ 0.5 I at a straight surface.
pub(super) const MIN_MOMENT: f64 = 0.15;

/// A particle with fewer active pairs than this has no gradient (it counts as detached).
const MIN_ACTIVE_PAIRS: usize = 3;

/// |det M| below which the moment matrix counts as singular.
const SINGULAR_MOMENT: f64 = 1e-12;

/// Ratio of two neighbours' undamaged Young's moduli above which they lie on the two sides of a
/// material interface, where a particle reads the strain of its stress from its own side
/// (docs/model.md §6): aggregate against ITZ is 3, steel against mortar 7.1; ITZ against mortar
/// (1.17) and the ITZ's blended layers are one side.
const INTERFACE_CONTRAST: f64 = 1.5;

/// Stiffness left to an inactive particle's own displacement, as a fraction of E·V/dx²: enough
/// to keep the system definite, far too small to carry load.
const INACTIVE_SPRING: f64 = 1e-9;

pub(super) struct TotalLagrangian {
    hourglass: f64,
    /// Per pair, zero when the pair is inactive (either end failed): V_j ∇_i W_ij.
    pg: Vec<[f32; 2]>,
    /// Per pair: x_j − x_i.
    px: Vec<[f32; 2]>,
    /// Per pair, zero when inactive: W_ij / r_ij² (symmetric in i, j).
    pw: Vec<f32>,
    // The per-particle fields are stored as structure of arrays (one Vec per component), so
    // that the lattice operator's row loops read each component as a contiguous run and
    // vectorise.
    /// Per particle, zero when inactive: L_i = M_i⁻¹, components [xx, xy, yx, yy].
    pub(super) l: [Vec<f64>; 4],
    /// Per particle, zero when inactive: hourglass factor c_i with w_ij = c_i W_ij / r_ij².
    pub(super) c_hg: Vec<f64>,
    /// Per particle: Σ_j V_j ∇_i W_ij over active pairs (uncorrected), components [x, y].
    gsum: [Vec<f64>; 2],
    /// Per particle: Σ_j (W_ij / r_ij²) x_ij ⊗ x_ij over active pairs, components [xx, xy, yy];
    /// with it the hourglass moment Q_i comes out of the same neighbour loop as H_i.
    wxx: [Vec<f64>; 3],
    /// Per particle: Σ_j (W_ij / r_ij²) x_ij over active pairs (zero on a full stencil).
    wx: [Vec<f64>; 2],
    /// Per particle: the spring of an inactive particle (0 when active).
    spring: Vec<f64>,
    /// The sliding core's springs on the mortar's inner face, if the scene has one.
    support: Option<Support>,
    /// Per particle: the 2×2 diagonal block of K, [xx, xy, yy].
    pub(super) diag: Vec<[f64; 3]>,
    /// Per particle: has a gradient and carries stress.
    pub(super) active: Vec<bool>,
    /// Reused per-particle buffer of [`Self::apply`].
    scratch: std::sync::Mutex<Vec<([f64; 4], [f64; 4])>>,
    /// The lattice form of the pair data, when the particles are on one lattice.
    lattice: Option<Grid>,
    /// Whether [`Self::apply`] uses the lattice form (else the per-pair arrays).
    pub(super) use_lattice: bool,
    /// Whether the lattice's cell masks hold every pair's activity (false once pairs carry
    /// factors between 0 and 1 or are cut by a crack between their ends: then the lattice form
    /// reads each pair's factor from [`Grid::pair_factor`]).
    lattice_exact: bool,
    /// Per pair: the crack band's factor η_ij of the last rebuild (empty without the
    /// visibility rule or a lattice), for the lattice form's per-offset table.
    pair_eta: Vec<f64>,
    /// Per pair: whether its ends lie on the two sides of a material interface (empty when the
    /// stress reads the strain over the whole kernel, [`InterfaceStrain::Kernel`]).
    across: Vec<bool>,
    /// Per particle with pairs across an interface whose own side spans the plane: L_i of its
    /// own side's pairs, from which its stress is read ([`InterfaceStrain::OwnSide`]).
    own_side: Vec<Option<[f64; 4]>>,
}

/// How the rebuild decides each pair's activity η_ij.
#[derive(Clone, Copy)]
pub(super) struct PairActivity<'a> {
    /// η of each particle: intact or failed.
    pub(super) intact: &'a [bool],
    /// The particles outside the body (a sliding core's, [`Support`]): every pair with one of
    /// them at an end is cut, whatever the rule.
    pub(super) held: &'a [bool],
    /// The crack-band model's rule (docs/model.md §7.2): η_ij = the square of the weakest
    /// stiffness factor on the pair's segment, ends included ([`Visibility::factor`]). `None`:
    /// the seed's η_ij = η_i η_j.
    pub(super) visible: Option<(&'a [f64], &'a Visibility)>,
    /// Whether the lattice masks represent the activities (no partly damaged particle and no
    /// pair cut between its ends).
    pub(super) lattice_exact: bool,
}

impl PairActivity<'_> {
    /// The crack-band factor of pair `p` (i to j), or `None` under the seed's rule.
    #[inline]
    fn factor(&self, p: usize, i: usize, j: usize) -> Option<f64> {
        self.visible.map(|(s, v)| v.factor(p, i, j, s))
    }
}

/// The lattice stencil with the per-cell fields the lattice operator reads (row-blocked, see
/// [`LatticeStencil`]).
struct Grid {
    stencil: LatticeStencil,
    /// Per cell: 1 for an intact particle, 0 for a failed one or an empty cell.
    mask: Vec<f64>,
    /// Per cell: the hourglass factor c_i (0 when inactive or empty).
    c_hg: Vec<f64>,
    /// Per cell and forward stencil entry (row-blocked, one component per forward entry, see
    /// [`LatticeStencil::scatter_pair_values`]): the factor η of the pair from the cell's
    /// particle to its neighbour at that offset under the crack band's visibility rule (0 for
    /// an empty neighbour cell); empty until that rule is set.
    pair_factor: Vec<f64>,
    /// Reused per-cell buffers of the displacement (2 components) and of pass 1's H and T L
    /// (8 components); empty cells stay 0.
    scratch: std::sync::Mutex<(Vec<f64>, Vec<f64>)>,
    /// Per particle: the Lamé constants λ and μ, as arrays for the row loops (the same values
    /// as the materials' per-particle structs).
    lambda: Vec<f64>,
    mu: Vec<f64>,
}

/// What the rebuild computes for one touched particle.
struct ParticleOperator {
    i: usize,
    /// L_i = M_i⁻¹, [xx, xy, yx, yy].
    l: [f64; 4],
    /// The hourglass factor c_i.
    c: f64,
    /// Σ_j V_j ∇_i W_ij over active pairs.
    gsum: [f64; 2],
    /// Σ_j (W_ij / r_ij²) x_ij ⊗ x_ij, [xx, xy, yy].
    wxx: [f64; 3],
    /// Σ_j (W_ij / r_ij²) x_ij.
    wx: [f64; 2],
    /// Has a gradient and carries stress.
    active: bool,
    /// L_i of its own side's pairs, next to a material interface.
    own_side: Option<[f64; 4]>,
}

impl ParticleOperator {
    fn inactive(i: usize) -> Self {
        ParticleOperator {
            i,
            l: [0.0; 4],
            c: 0.0,
            gsum: [0.0; 2],
            wxx: [0.0; 3],
            wx: [0.0; 2],
            active: false,
            own_side: None,
        }
    }
}

/// The sums of pass 1 over a particle's pairs: A = Σ_j (u_j − u_i) ⊗ V_j ∇_i W_ij and
/// Aω = Σ_j ω_ij (u_j − u_i) ⊗ x_ij, row-major.
#[derive(Clone, Copy, Default)]
struct PairSums {
    a: [f64; 4],
    aw: [f64; 4],
}

impl PairSums {
    #[inline(always)]
    fn add(&mut self, d: [f64; 2], g: [f64; 2], x: [f64; 2], w: f64) {
        self.a[0] += d[0] * g[0];
        self.a[1] += d[0] * g[1];
        self.a[2] += d[1] * g[0];
        self.a[3] += d[1] * g[1];
        let (wdx, wdy) = (w * d[0], w * d[1]);
        self.aw[0] += wdx * x[0];
        self.aw[1] += wdx * x[1];
        self.aw[2] += wdy * x[0];
        self.aw[3] += wdy * x[1];
    }
}

impl TotalLagrangian {
    /// The operator of `topo`, in lattice form where `stencil` is given (its geometry snapped
    /// into `topo`, see [`LatticeStencil::snap`]).
    pub(super) fn new(
        topo: &Topology,
        hourglass: f64,
        stencil: Option<LatticeStencil>,
        interface: InterfaceStrain,
    ) -> Self {
        let n = topo.n;
        let pairs = topo.nbrs.len();
        // The interfaces are those of the undamaged materials: damage does not move them.
        let across = match interface {
            InterfaceStrain::Kernel => Vec::new(),
            InterfaceStrain::OwnSide => (0..n)
                .into_par_iter()
                .flat_map_iter(|i| {
                    topo.neighbours(i).iter().map(move |&j| {
                        let (a, b) = (topo.youngs[i], topo.youngs[j as usize]);
                        a.max(b) > INTERFACE_CONTRAST * a.min(b)
                    })
                })
                .collect(),
        };
        let mut op = TotalLagrangian {
            hourglass,
            pg: vec![[0.0; 2]; pairs],
            px: topo.sep.iter().map(|s| [s[0] as f32, s[1] as f32]).collect(),
            pw: vec![0.0; pairs],
            l: std::array::from_fn(|_| vec![0.0; n]),
            c_hg: vec![0.0; n],
            gsum: std::array::from_fn(|_| vec![0.0; n]),
            wxx: std::array::from_fn(|_| vec![0.0; n]),
            wx: std::array::from_fn(|_| vec![0.0; n]),
            spring: vec![0.0; n],
            support: None,
            diag: vec![[0.0; 3]; n],
            active: vec![false; n],
            scratch: std::sync::Mutex::new(Vec::new()),
            lattice: stencil.map(|stencil| Grid {
                mask: vec![0.0; stencil.cells],
                c_hg: vec![0.0; stencil.cells],
                pair_factor: Vec::new(),
                scratch: std::sync::Mutex::new((vec![0.0; 2 * stencil.cells], vec![0.0; 8 * stencil.cells])),
                stencil,
                lambda: topo.elastic.iter().map(|e| e.lambda).collect(),
                mu: topo.elastic.iter().map(|e| e.mu).collect(),
            }),
            use_lattice: true,
            lattice_exact: true,
            pair_eta: Vec::new(),
            across,
            own_side: vec![None; n],
        };
        let everyone = vec![true; n];
        let nobody = vec![false; n];
        op.rebuild(topo, PairActivity { intact: &everyone, held: &nobody, visible: None, lattice_exact: true }, None);
        op
    }

    /// Whether [`Self::apply`] runs on the lattice form now.
    pub(super) fn lattice_in_use(&self) -> bool {
        self.use_lattice && self.lattice.is_some()
    }

    /// The smallest eigenvalue of particle i's damage-weighted moment Σ η V ∇W ⊗ x over the
    /// largest η of its pairs: what the detachment test read before it read the geometry.
    #[cfg(test)]
    pub(super) fn weighted_moment_over_max_eta(
        &self,
        topo: &Topology,
        stiffness: &[f64],
        visibility: &Visibility,
        i: usize,
    ) -> f64 {
        let (mut m, mut eta_max) = ([0.0f64; 4], 0.0f64);
        for p in topo.offsets[i]..topo.offsets[i + 1] {
            let (g, x) = (self.pg[p], self.px[p]);
            add_moment(&mut m, [g[0] as f64, g[1] as f64], [x[0] as f64, x[1] as f64]);
            eta_max = eta_max.max(visibility.factor(p, i, topo.nbrs[p] as usize, stiffness));
        }
        smallest_eigenvalue(m) / eta_max
    }

    /// The lattice form's per-entry pair factors (empty before the visibility rule is set).
    #[cfg(test)]
    pub(super) fn lattice_pair_factors(&self) -> &[f64] {
        self.lattice.as_ref().map_or(&[], |g| &g.pair_factor)
    }

    /// Sets the Lamé constants of particle i in the lattice form's arrays (after damage; the
    /// per-pair form reads the materials directly).
    pub(super) fn set_moduli(&mut self, i: usize, lambda: f64, mu: f64) {
        if let Some(grid) = self.lattice.as_mut() {
            grid.lambda[i] = lambda;
            grid.mu[i] = mu;
        }
    }

    /// Chooses the lattice sweeps' vector or scalar path (see [`LatticeStencil::set_vectors`]);
    /// returns whether vectors are in use.
    pub(super) fn set_vectors(&mut self, on: bool) -> bool {
        self.lattice.as_mut().is_some_and(|g| g.stencil.set_vectors(on))
    }

    /// Recomputes the operator after failures (`intact` false for failed particles). With
    /// `around`, only the pairs and particles within one support of those particles change.
    pub(super) fn rebuild(&mut self, topo: &Topology, pairs: PairActivity<'_>, around: Option<&[usize]>) {
        let intact = pairs.intact;
        let n = topo.n;
        let mut touched = vec![around.is_none(); n];
        if let Some(list) = around {
            for &f in list {
                touched[f] = true;
                for &j in topo.neighbours(f) {
                    touched[j as usize] = true;
                }
            }
        }
        // The lattice form's pair factors follow the visibility rule's η where it is set.
        let factors = pairs.visible.is_some() && self.lattice.is_some();
        if factors && self.pair_eta.is_empty() {
            self.pair_eta = vec![0.0; topo.nbrs.len()];
            touched.iter_mut().for_each(|t| *t = true);
        }
        // Pair data of touched rows, written through per-row slices.
        let mut pg_rows = split_rows(&mut self.pg, &topo.offsets);
        let mut pw_rows = split_rows(&mut self.pw, &topo.offsets);
        let mut eta_rows = if factors { split_rows(&mut self.pair_eta, &topo.offsets) } else { Vec::new() };
        eta_rows.resize_with(n, || &mut []);
        pg_rows
            .par_iter_mut()
            .zip(pw_rows.par_iter_mut())
            .zip(eta_rows.par_iter_mut())
            .enumerate()
            .filter(|(i, _)| touched[*i])
            .for_each(|(i, ((pg, pw), etas))| {
                for (k, p) in (topo.offsets[i]..topo.offsets[i + 1]).enumerate() {
                    let j = topo.nbrs[p] as usize;
                    let g = topo.grad_raw[p];
                    let s = topo.sep[p];
                    let r2 = s[0] * s[0] + s[1] * s[1];
                    if pairs.held[i] || pairs.held[j] {
                        pg[k] = [0.0; 2];
                        pw[k] = 0.0;
                        if let Some(e) = etas.get_mut(k) {
                            *e = 0.0;
                        }
                        continue;
                    }
                    match pairs.factor(p, i, j) {
                        None => {
                            let on = intact[i] && intact[j];
                            pg[k] = if on { [g[0] as f32, g[1] as f32] } else { [0.0; 2] };
                            pw[k] = if on { (topo.w[p] / r2) as f32 } else { 0.0 };
                        }
                        Some(eta) => {
                            pg[k] = [(eta * g[0]) as f32, (eta * g[1]) as f32];
                            pw[k] = (eta * topo.w[p] / r2) as f32;
                            if let Some(e) = etas.get_mut(k) {
                                *e = eta;
                            }
                        }
                    }
                }
            });
        drop((pg_rows, pw_rows, eta_rows));
        if factors {
            let grid = self.lattice.as_mut().expect("factors need the lattice");
            grid.stencil.scatter_pair_values(topo, &self.pair_eta, &touched, &mut grid.pair_factor);
        }
        // Per-particle correction matrices and hourglass factors of the touched particles.
        let rows: Vec<ParticleOperator> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .filter(|&i| touched[i])
            .map(|i| {
                let range = topo.offsets[i]..topo.offsets[i + 1];
                let (mut m, mut wsum, mut count) = ([0.0f64; 4], 0.0, 0);
                // The moment of the pairs that carry anything, each at full weight: the
                // geometry the gradient rests on, whatever the damage weights (§7.2).
                let mut m_visible = [0.0f64; 4];
                // The same two moments over the pairs of its own side of an interface.
                let (mut m_own, mut m_own_visible, mut count_own, mut crosses) = ([0.0f64; 4], [0.0f64; 4], 0, false);
                let mut gs = [0.0f64; 2];
                let (mut wxx, mut wx) = ([0.0f64; 3], [0.0f64; 2]);
                for p in range.clone() {
                    let g = self.pg[p];
                    if g == [0.0; 2] {
                        continue;
                    }
                    let (gx, gy) = (g[0] as f64, g[1] as f64);
                    let x = self.px[p];
                    let (xx, xy) = (x[0] as f64, x[1] as f64);
                    let w = self.pw[p] as f64;
                    wxx[0] += w * xx * xx;
                    wxx[1] += w * xx * xy;
                    wxx[2] += w * xy * xy;
                    wx[0] += w * xx;
                    wx[1] += w * xy;
                    add_moment(&mut m, [gx, gy], [xx, xy]);
                    gs[0] += gx;
                    gs[1] += gy;
                    let eta = pairs.factor(p, i, topo.nbrs[p] as usize).unwrap_or(1.0);
                    // (Rounded as `pg` is at η = 1, so that without damage this is `m` exactly.)
                    let g1 = topo.grad_raw[p].map(|g| g as f32 as f64);
                    add_moment(&mut m_visible, g1, [xx, xy]);
                    wsum += topo.volume * topo.w[p] * eta;
                    count += 1;
                    if self.across.get(p).copied().unwrap_or(false) {
                        crosses = true;
                    } else {
                        add_moment(&mut m_own, [gx, gy], [xx, xy]);
                        add_moment(&mut m_own_visible, g1, [xx, xy]);
                        count_own += 1;
                    }
                }
                let det = m[0] * m[3] - m[1] * m[2];
                // A particle is detached when its visible pairs do not span the plane: too few,
                // or their moment (≈ I on a full stencil, ≈ 0.5 I at a straight surface) nearly
                // singular. The test is on the pairs' geometry, not on their damage weights η:
                // every term of M = Σ η V ∇W ⊗ x is positive semi-definite, so M is invertible
                // whenever the unweighted moment is. (It was on M / max η: then a surface
                // particle whose inward pairs were weakened by damaged neighbours counted as
                // cut off and was taken to crack through, dissipating G_f·dx — 92 % of the crack
                // band's energy in D1 came from such releases, docs/model.md §7.2.)
                let det_visible = m_visible[0] * m_visible[3] - m_visible[1] * m_visible[2];
                let lambda_min = smallest_eigenvalue(m_visible);
                if !intact[i]
                    || pairs.held[i]
                    || count < MIN_ACTIVE_PAIRS
                    || lambda_min < MIN_MOMENT
                    || det_visible.abs() < SINGULAR_MOMENT
                    || det == 0.0
                {
                    return ParticleOperator::inactive(i);
                }
                let l = inverse(m, det);
                let gsum = gs;
                // w_ij = γ V E_i (V W_ij / Σ_j V W_ij) / r_ij²: per particle, the penalty has the
                // scale of the elastic energy density E (δ/r)² whatever the neighbour count.
                let c = self.hourglass * topo.volume * topo.youngs[i] * topo.volume / wsum;
                // Next to an interface the kernel mixes the two sides' strains, which jump there
                // (a mortar row against a 7× stiffer core read 23 % too much hoop stress): the
                // stress is read from the particle's own side where that side spans the plane.
                let det_own = m_own[0] * m_own[3] - m_own[1] * m_own[2];
                let own_side = (crosses
                    && count_own >= MIN_ACTIVE_PAIRS
                    && smallest_eigenvalue(m_own_visible) >= MIN_MOMENT
                    && det_own != 0.0)
                    .then(|| inverse(m_own, det_own));
                ParticleOperator { i, l, c, gsum, wxx, wx, active: true, own_side }
            })
            .collect();
        for ParticleOperator { i, l, c, gsum, wxx, wx, active, own_side } in rows {
            self.own_side[i] = own_side;
            set(&mut self.l, i, l);
            self.c_hg[i] = c;
            set(&mut self.gsum, i, gsum);
            set(&mut self.wxx, i, wxx);
            set(&mut self.wx, i, wx);
            self.active[i] = active;
            self.spring[i] =
                if active { 0.0 } else { INACTIVE_SPRING * topo.youngs[i] * topo.volume / (topo.dx * topo.dx) };
            if let Some(grid) = self.lattice.as_mut() {
                let cell = grid.stencil.cell_of[i] as usize;
                grid.mask[cell] = if intact[i] && !pairs.held[i] { 1.0 } else { 0.0 };
                grid.c_hg[cell] = c;
            }
        }
        // K_kk reads the rows of k and of its neighbours: one more ring than `touched`.
        let ring = around.map(|_| {
            let mut ring = touched.clone();
            for (i, _) in touched.iter().enumerate().filter(|(_, &t)| t) {
                for &j in topo.neighbours(i) {
                    ring[j as usize] = true;
                }
            }
            ring
        });
        self.compute_diagonal(topo, ring.as_deref());
        self.lattice_exact = pairs.lattice_exact;
    }

    /// H_i = Σ_j (u_j − u_i) ⊗ L_i V_j ∇_i W_ij as [Hxx, Hxy, Hyx, Hyy] (zero when inactive).
    #[inline]
    pub(super) fn gradient_of(&self, topo: &Topology, u: &[[f64; 2]], i: usize) -> [f64; 4] {
        self.corrected(i, self.raw_sum(topo, u, i, |_| true))
    }

    /// The gradient a particle's stress is read from: next to a material interface, that of its
    /// own side's pairs (exact for a field linear on that side), elsewhere [`Self::gradient_of`].
    pub(super) fn stress_gradient_of(&self, topo: &Topology, u: &[[f64; 2]], i: usize) -> [f64; 4] {
        match self.own_side[i] {
            None => self.gradient_of(topo, u, i),
            Some(l) => times_transpose(self.raw_sum(topo, u, i, |p| !self.across[p]), l),
        }
    }

    /// A = Σ_j (u_j − u_i) ⊗ V_j ∇_i W_ij over the pairs `keep` admits, [xx, xy, yx, yy].
    #[inline]
    fn raw_sum(&self, topo: &Topology, u: &[[f64; 2]], i: usize, keep: impl Fn(usize) -> bool) -> [f64; 4] {
        let mut a = [0.0f64; 4];
        let ui = u[i];
        for p in topo.offsets[i]..topo.offsets[i + 1] {
            if !keep(p) {
                continue;
            }
            let g = self.pg[p];
            let uj = u[topo.nbrs[p] as usize];
            let (dx, dy) = (uj[0] - ui[0], uj[1] - ui[1]);
            let (gx, gy) = (g[0] as f64, g[1] as f64);
            a[0] += dx * gx;
            a[1] += dx * gy;
            a[2] += dy * gx;
            a[3] += dy * gy;
        }
        a
    }

    /// H = A Lᵀ: the corrected displacement gradient of particle i from its raw sum A.
    #[inline(always)]
    fn corrected(&self, i: usize, a: [f64; 4]) -> [f64; 4] {
        times_transpose(a, get(&self.l, i))
    }

    /// Stress [σxx, σyy, σxy] of every particle for displacement u (Pa).
    pub(super) fn stresses(&self, topo: &Topology, mat: &Materials, u: &[[f64; 2]]) -> Vec<[f64; 3]> {
        (0..topo.n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| if self.active[i] { stress(mat, i, self.stress_gradient_of(topo, u, i), true) } else { [0.0; 3] })
            .collect()
    }

    /// out = the `terms` of ∂Π/∂u at u (see [`Terms`]).
    pub(super) fn apply(&self, topo: &Topology, mat: &Materials, u: &[[f64; 2]], terms: Terms, out: &mut [[f64; 2]]) {
        let (shrinkage, elastic) = (terms.shrinkage(), terms.elastic());
        // A history's eigenstress (docs/model.md §5.2) is a full tensor, which only the per-pair
        // form reads; it enters the load alone, computed once a solve.
        let tensor_load = shrinkage && mat.eigenstress.is_some();
        match self.lattice.as_ref().filter(|_| self.use_lattice && !tensor_load) {
            Some(grid) => self.apply_lattice(grid, topo, mat, u, shrinkage, elastic, out),
            None => self.apply_pairs(topo, mat, u, shrinkage, elastic, out),
        }
        if let Some(support) = self.support.as_ref().filter(|_| elastic) {
            support.add_forces(u, out);
        }
    }

    /// Rests the body on a sliding core's springs (call [`Self::rebuild`] after it, which
    /// takes them into the diagonal).
    pub(super) fn set_support(&mut self, support: Support) {
        self.support = Some(support);
    }

    /// The sliding core's springs, if any.
    #[cfg(test)]
    pub(super) fn support(&self) -> Option<&Support> {
        self.support.as_ref()
    }

    /// [`Self::apply`] from the per-pair arrays.
    fn apply_pairs(
        &self,
        topo: &Topology,
        mat: &Materials,
        u: &[[f64; 2]],
        shrinkage: bool,
        elastic: bool,
        out: &mut [[f64; 2]],
    ) {
        let n = topo.n;
        // Pass 1, per particle: H_i, σ_i, Q_i = Σ_j w_ij δ_ij ⊗ x_ij, and from them
        // T_i L_i with T_i = V σ_i − Q_i (the "stress" of the force pass).
        // The per-particle buffer is reused between calls: a fresh allocation of this size each
        // iteration costs page faults that showed as a third of the run time on small disks.
        let mut per = self.scratch.lock().expect("not poisoned");
        per.resize(n, ([0.0; 4], [0.0; 4]));
        per.par_iter_mut().with_min_len(CHUNK).enumerate().for_each(|(i, slot)| {
            *slot = if self.active[i] {
                let mut sums = PairSums::default();
                let ui = u[i];
                for p in topo.offsets[i]..topo.offsets[i + 1] {
                    let (g, x) = (self.pg[p], self.px[p]);
                    let uj = u[topo.nbrs[p] as usize];
                    let d = [uj[0] - ui[0], uj[1] - ui[1]];
                    sums.add(d, [g[0] as f64, g[1] as f64], [x[0] as f64, x[1] as f64], self.pw[p] as f64);
                }
                self.particle_terms(topo, mat, i, sums, shrinkage, elastic)
            } else {
                ([0.0; 4], [0.0; 4])
            };
        });
        let per = &*per;

        // Pass 2, per particle k:
        //   ∂Π/∂u_k = Σ_j [T_j g_jk + w_jk δ_jk] − T_k Σ_j g_kj − Σ_j w_kj δ_kj,
        // with g_jk = −L_j V_k ∇_k W_kj (the reverse pair) and x_jk = −x_kj.
        out.par_iter_mut().with_min_len(CHUNK).enumerate().for_each(|(k, o)| {
            let uk = u[k];
            let (hk, tlk) = per[k];
            let ck = self.c_hg[k];
            let mut acc = [0.0f64; 2];
            let mut hg = [0.0f64; 2];
            // Σ_j [w_jk δ_jk − w_kj δ_kj] with w_jk δ_jk = c_j ω (u_k − u_j + H_j x_kj) and
            // w_kj δ_kj = c_k ω (u_j − u_k − H_k x_kj): per pair ω [(c_j + c_k)(u_k − u_j) +
            // c_j H_j x_kj], plus c_k H_k Σ_j ω x_kj once per particle. Inactive pairs have
            // ω = 0 and a zero gradient, so they add nothing and need no branch.
            for p in topo.offsets[k]..topo.offsets[k + 1] {
                let g = self.pg[p];
                let w = self.pw[p] as f64;
                let j = topo.nbrs[p] as usize;
                let (gx, gy) = (g[0] as f64, g[1] as f64);
                let (hj, tlj) = per[j];
                // −(T_j L_j) ∇: the reverse gradient.
                acc[0] -= tlj[0] * gx + tlj[1] * gy;
                acc[1] -= tlj[2] * gx + tlj[3] * gy;
                let x = self.px[p];
                let (xx, xy) = (x[0] as f64, x[1] as f64);
                let uj = u[j];
                let wc = w * (self.c_hg[j] + ck);
                let wj = w * self.c_hg[j];
                hg[0] += wc * (uk[0] - uj[0]) + wj * (hj[0] * xx + hj[1] * xy);
                hg[1] += wc * (uk[1] - uj[1]) + wj * (hj[2] * xx + hj[3] * xy);
            }
            *o = self.force_of(k, uk, (hk, tlk), acc, hg, shrinkage, elastic);
        });
    }

    /// [`Self::apply`] on the lattice (see [`super::lattice`]): the same sums, with the pair
    /// geometry from the stencil and a pair's activity from the cell masks (or, once the crack
    /// band damages a particle, from its per-entry factors η), swept row by row of the grid. A
    /// failed or empty neighbour cell has mask 0, c = 0 and (H, T L) = 0.
    #[allow(clippy::too_many_arguments)]
    fn apply_lattice(
        &self,
        grid: &Grid,
        topo: &Topology,
        mat: &Materials,
        u: &[[f64; 2]],
        shrinkage: bool,
        elastic: bool,
        out: &mut [[f64; 2]],
    ) {
        let st = &grid.stencil;
        let w = st.width;
        // The masks while they hold every pair's activity, else the crack band's factors.
        let factors = if self.lattice_exact {
            lattice::PairFactors::Mask(&grid.mask)
        } else {
            lattice::PairFactors::PerEntry(&grid.pair_factor)
        };
        let mut guard = grid.scratch.lock().expect("not poisoned");
        let (disp, per) = &mut *guard;
        disp.par_chunks_mut(2 * w).zip(&st.rows).for_each(|(block, row)| {
            for k in 0..row.count {
                let v = u[row.first + k];
                block[row.x_lo + k] = v[0];
                block[w + row.x_lo + k] = v[1];
            }
        });
        let disp = &*disp;
        // The tails' flags as factors, so that their loops have no branches: the volume where
        // the elastic stress counts, 1 where σ_s does, and 1 where an inactive particle's spring
        // does (see `particle_terms` and `force_of`, which they follow term for term).
        let volume = if elastic { topo.volume } else { 0.0 };
        let with_shrinkage = if shrinkage { 1.0 } else { 0.0 };
        let with_spring = if elastic && !shrinkage { 1.0 } else { 0.0 };
        per.par_chunks_mut(8 * w).zip(&st.rows).enumerate().for_each_init(Vec::new, |sums, (r, (block, row))| {
            let l = row.count;
            if l == 0 {
                return;
            }
            sums.resize(8 * l, 0.0);
            st.vectorised(
                #[inline(always)]
                move || {
                    lattice::pair_sums_row(st, r, disp, factors, sums);
                    let span = row.first..row.first + l;
                    let c = &grid.c_hg[lattice::at(st, 1, r, 0, [0, 0])..][..l];
                    let [l0, l1, l2, l3] = self.l.each_ref().map(|v| &v[span.clone()]);
                    let [m0, m1, m2] = self.wxx.each_ref().map(|v| &v[span.clone()]);
                    let [h0, h1, h2, h3, t0, t1, t2, t3] = {
                        let mut fields = block.chunks_mut(w).map(|f| &mut f[row.x_lo..][..l]);
                        std::array::from_fn(|_| fields.next().expect("8 fields"))
                    };
                    stress_terms_row(
                        sums,
                        [l0, l1, l2, l3, &grid.lambda[span.clone()], &grid.mu[span.clone()], c, m0, m1, m2],
                        &mat.shrinkage_stress[span],
                        (volume, with_shrinkage),
                        h0,
                        h1,
                        h2,
                        h3,
                        t0,
                        t1,
                        t2,
                        t3,
                    );
                },
            );
        });
        let per = &*per;
        let mut out_rows = Vec::with_capacity(st.rows.len());
        let mut rest = out;
        for row in &st.rows {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(row.count);
            out_rows.push(head);
            rest = tail;
        }
        out_rows.into_par_iter().zip(&st.rows).enumerate().for_each_init(Vec::new, |sums, (r, (o, row))| {
            let l = row.count;
            if l == 0 {
                return;
            }
            sums.resize(4 * l, 0.0);
            st.vectorised(#[inline(always)]
            move || {
                lattice::force_sums_row(st, r, per, disp, &grid.c_hg, factors, sums);
                let span = row.first..row.first + l;
                let own = |fields: usize, f: usize| lattice::at(st, fields, r, f, [0, 0]);
                let (m, ck) = (&grid.mask[own(1, 0)..][..l], &grid.c_hg[own(1, 0)..][..l]);
                let (ux, uy) = (&disp[own(2, 0)..][..l], &disp[own(2, 1)..][..l]);
                let [h0, h1, h2, h3, t0, t1, t2, t3] = std::array::from_fn(|f| &per[own(8, f)..][..l]);
                let [wx0, wx1] = self.wx.each_ref().map(|v| &v[span.clone()]);
                let [gs0, gs1] = self.gsum.each_ref().map(|v| &v[span.clone()]);
                let spring = &self.spring[span.clone()];
                let [f0, f1, q0, q1] = std::array::from_fn(|f| &sums[f * l..][..l]);
                exactly!(l; m, ck, ux, uy, h0, h1, h2, h3, t0, t1, t2, t3, wx0, wx1, gs0, gs1, spring, f0, f1, q0, q1);
                exactly!(l; mut o);
                for k in 0..l {
                    // A failed particle (mask 0) keeps none of its pair sums; then as `force_of`.
                    let hg0 = q0[k] * m[k] + ck[k] * (h0[k] * wx0[k] + h1[k] * wx1[k]);
                    let hg1 = q1[k] * m[k] + ck[k] * (h2[k] * wx0[k] + h3[k] * wx1[k]);
                    let acc0 = f0[k] * m[k] - (t0[k] * gs0[k] + t1[k] * gs1[k]);
                    let acc1 = f1[k] * m[k] - (t2[k] * gs0[k] + t3[k] * gs1[k]);
                    let s = with_spring * spring[k];
                    o[k] = [acc0 + hg0 + s * ux[k], acc1 + hg1 + s * uy[k]];
                }
            });
        });
    }

    /// The end of pass 2 for particle k, shared by both forms: the per-particle hourglass
    /// term c_k H_k Σ_j ω x_kj, −T_k Σ_j g_kj and the spring of an inactive particle.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn force_of(
        &self,
        k: usize,
        uk: [f64; 2],
        (hk, tlk): ([f64; 4], [f64; 4]),
        mut acc: [f64; 2],
        mut hg: [f64; 2],
        shrinkage: bool,
        elastic: bool,
    ) -> [f64; 2] {
        let ck = self.c_hg[k];
        let wx = get(&self.wx, k);
        hg[0] += ck * (hk[0] * wx[0] + hk[1] * wx[1]);
        hg[1] += ck * (hk[2] * wx[0] + hk[3] * wx[1]);
        // −T_k Σ_j g_kj = −(T_k L_k) Σ_j V_j ∇_k W_kj.
        let gs = get(&self.gsum, k);
        acc[0] -= tlk[0] * gs[0] + tlk[1] * gs[1];
        acc[1] -= tlk[2] * gs[0] + tlk[3] * gs[1];
        let s = if elastic && !shrinkage { self.spring[k] } else { 0.0 };
        [acc[0] + hg[0] + s * uk[0], acc[1] + hg[1] + s * uk[1]]
    }

    /// Pass 1 of [`Self::apply`] for active particle i from its pair sums: H_i and T_i L_i with
    /// T_i = V σ_i − Q_i, Q_i = Σ_j w_ij δ_ij ⊗ x_ij.
    #[inline(always)]
    fn particle_terms(
        &self,
        topo: &Topology,
        mat: &Materials,
        i: usize,
        PairSums { a, aw }: PairSums,
        shrinkage: bool,
        elastic: bool,
    ) -> ([f64; 4], [f64; 4]) {
        let v = topo.volume;
        let (h, l) = (self.corrected(i, a), get(&self.l, i));
        let mut t = if elastic {
            let s = stress(mat, i, h, shrinkage);
            [v * s[0], v * s[2], v * s[2], v * s[1]]
        } else {
            [0.0; 4]
        };
        let c = self.c_hg[i];
        if c != 0.0 {
            // Q = Σ_j ω (u_j − u_i − H x) ⊗ x = Aω − H Σ_j ω x ⊗ x.
            let m = get(&self.wxx, i);
            let q = [
                aw[0] - (h[0] * m[0] + h[1] * m[1]),
                aw[1] - (h[0] * m[1] + h[1] * m[2]),
                aw[2] - (h[2] * m[0] + h[3] * m[1]),
                aw[3] - (h[2] * m[1] + h[3] * m[2]),
            ];
            for k in 0..4 {
                t[k] -= c * q[k];
            }
        }
        // T L (2×2 product, row-major).
        let tl = [
            t[0] * l[0] + t[1] * l[2],
            t[0] * l[1] + t[1] * l[3],
            t[2] * l[0] + t[3] * l[2],
            t[2] * l[1] + t[3] * l[3],
        ];
        (h, tl)
    }

    /// The 2×2 diagonal blocks of K (elastic + hourglass + spring), for the preconditioner; with
    /// `only`, just of the particles it marks (the others keep theirs).
    fn compute_diagonal(&mut self, topo: &Topology, only: Option<&[bool]>) {
        let n = topo.n;
        let this = &*self;
        let diag: Vec<(usize, [f64; 3])> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .filter(|&k| only.is_none_or(|o| o[k]))
            .map(|k| {
                let mut d = [0.0f64; 3];
                // K_kk = Σ_i V_i [(λ+μ) c cᵀ + μ |c|² I] over the rows i whose H_i involves u_k,
                // with c = c_ik its coefficient: c_kk = −gsum_k, c_jk = −L_j V ∇_k W_kj.
                let add = |d: &mut [f64; 3], i: usize, c: [f64; 2]| {
                    let e = &topo.elastic[i];
                    let c2 = c[0] * c[0] + c[1] * c[1];
                    d[0] += topo.volume * ((e.lambda + e.mu) * c[0] * c[0] + e.mu * c2);
                    d[1] += topo.volume * (e.lambda + e.mu) * c[0] * c[1];
                    d[2] += topo.volume * ((e.lambda + e.mu) * c[1] * c[1] + e.mu * c2);
                };
                let mut hg = 0.0;
                if this.active[k] {
                    let (l, gs) = (get(&this.l, k), get(&this.gsum, k));
                    let ckk = [-(l[0] * gs[0] + l[1] * gs[1]), -(l[2] * gs[0] + l[3] * gs[1])];
                    add(&mut d, k, ckk);
                    for p in topo.offsets[k]..topo.offsets[k + 1] {
                        let x = this.px[p];
                        let a = -1.0 - (ckk[0] * x[0] as f64 + ckk[1] * x[1] as f64);
                        hg += this.c_hg[k] * this.pw[p] as f64 * a * a;
                    }
                }
                for p in topo.offsets[k]..topo.offsets[k + 1] {
                    let j = topo.nbrs[p] as usize;
                    if !this.active[j] || this.pw[p] == 0.0 {
                        continue;
                    }
                    let g = this.pg[p];
                    let l = get(&this.l, j);
                    let cjk = [-(l[0] * g[0] as f64 + l[1] * g[1] as f64), -(l[2] * g[0] as f64 + l[3] * g[1] as f64)];
                    add(&mut d, j, cjk);
                    // Hourglass terms of H_j's pairs (j, m): a = [m == k] − c_jk·x_jm.
                    for q in topo.offsets[j]..topo.offsets[j + 1] {
                        let x = this.px[q];
                        let m = topo.nbrs[q] as usize;
                        let a = if m == k { 1.0 } else { 0.0 } - (cjk[0] * x[0] as f64 + cjk[1] * x[1] as f64);
                        hg += this.c_hg[j] * this.pw[q] as f64 * a * a;
                    }
                }
                d[0] += hg + this.spring[k];
                d[2] += hg + this.spring[k];
                if let Some(support) = &this.support {
                    support.add_to_diagonal(k, &mut d);
                }
                (k, d)
            })
            .collect();
        self.diag.resize(n, [0.0; 3]);
        for (k, d) in diag {
            self.diag[k] = d;
        }
    }
}

/// Pass 1's per-particle tail along one grid row of the lattice operator, as
/// [`TotalLagrangian::particle_terms`] term for term: from the pair sums (A, Aω) of each
/// particle to H (into h0..h3) and T L (into t0..t3). `fields` holds per particle L (4), λ, μ,
/// the hourglass factor c and Σ ω x ⊗ x (3); `scale` is (V where the elastic stress counts
/// else 0, 1 where σ_s does else 0). An inactive particle has L = 0, hence H = 0 and T L = 0.
/// (The outputs are separate parameters so that the compiler knows they do not overlap the
/// inputs: the loop then vectorises.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn stress_terms_row(
    sums: &[f64],
    fields: [&[f64]; 10],
    shrinkage_stress: &[f64],
    (volume, with_shrinkage): (f64, f64),
    h0: &mut [f64],
    h1: &mut [f64],
    h2: &mut [f64],
    h3: &mut [f64],
    t0: &mut [f64],
    t1: &mut [f64],
    t2: &mut [f64],
    t3: &mut [f64],
) {
    let l = h0.len();
    let [a0, a1, a2, a3, b0, b1, b2, b3] = std::array::from_fn(|f| &sums[f * l..][..l]);
    let [l0, l1, l2, l3, lam, mu, c, m0, m1, m2] = fields;
    let ss = shrinkage_stress;
    exactly!(l; a0, a1, a2, a3, b0, b1, b2, b3, l0, l1, l2, l3, lam, mu, ss, c, m0, m1, m2);
    exactly!(l; mut h0, h1, h2, h3, t0, t1, t2, t3);
    for k in 0..l {
        // H = A Lᵀ.
        let hxx = a0[k] * l0[k] + a1[k] * l1[k];
        let hxy = a0[k] * l2[k] + a1[k] * l3[k];
        let hyx = a2[k] * l0[k] + a3[k] * l1[k];
        let hyy = a2[k] * l2[k] + a3[k] * l3[k];
        // Plane-strain stress (docs/model.md §5), as `stress`.
        let tr = hxx + hyy;
        let s = with_shrinkage * ss[k];
        let sxx = lam[k] * tr + 2.0 * mu[k] * hxx + s;
        let syy = lam[k] * tr + 2.0 * mu[k] * hyy + s;
        let sxy = 2.0 * mu[k] * (0.5 * (hxy + hyx));
        // T = V σ − c Q with Q = Aω − H Σ ω x ⊗ x.
        let txx = volume * sxx - c[k] * (b0[k] - (hxx * m0[k] + hxy * m1[k]));
        let txy = volume * sxy - c[k] * (b1[k] - (hxx * m1[k] + hxy * m2[k]));
        let tyx = volume * sxy - c[k] * (b2[k] - (hyx * m0[k] + hyy * m1[k]));
        let tyy = volume * syy - c[k] * (b3[k] - (hyx * m1[k] + hyy * m2[k]));
        (h0[k], h1[k], h2[k], h3[k]) = (hxx, hxy, hyx, hyy);
        t0[k] = txx * l0[k] + txy * l2[k];
        t1[k] = txx * l1[k] + txy * l3[k];
        t2[k] = tyx * l0[k] + tyy * l2[k];
        t3[k] = tyx * l1[k] + tyy * l3[k];
    }
}

/// A Lᵀ of two row-major 2×2 matrices.
#[inline(always)]
fn times_transpose(a: [f64; 4], l: [f64; 4]) -> [f64; 4] {
    [a[0] * l[0] + a[1] * l[1], a[0] * l[2] + a[1] * l[3], a[2] * l[0] + a[3] * l[1], a[2] * l[2] + a[3] * l[3]]
}

/// The inverse of a 2×2 matrix [xx, xy, yx, yy] of determinant `det`.
#[inline(always)]
fn inverse(m: [f64; 4], det: f64) -> [f64; 4] {
    [m[3] / det, -m[1] / det, -m[2] / det, m[0] / det]
}

/// m += g ⊗ x, [xx, xy, yx, yy].
#[inline(always)]
fn add_moment(m: &mut [f64; 4], g: [f64; 2], x: [f64; 2]) {
    m[0] += g[0] * x[0];
    m[1] += g[0] * x[1];
    m[2] += g[1] * x[0];
    m[3] += g[1] * x[1];
}

/// The smallest eigenvalue of the symmetric part of a 2×2 matrix [xx, xy, yx, yy].
#[inline]
fn smallest_eigenvalue(m: [f64; 4]) -> f64 {
    let (tr, off) = (m[0] + m[3], 0.5 * (m[1] + m[2]));
    0.5 * tr - (0.25 * tr * tr - (m[0] * m[3] - off * off)).max(0.0).sqrt()
}

/// Plane-strain stress of particle i from its displacement gradient H (docs/model.md §5):
/// σ = λ tr ε I + 2μ ε (+ σ_s I + the history's eigenstress, §5.2).
#[inline]
fn stress(mat: &Materials, i: usize, h: [f64; 4], shrinkage: bool) -> [f64; 3] {
    let e = &mat.elastic[i];
    let (exx, eyy, exy) = (h[0], h[3], 0.5 * (h[1] + h[2]));
    let tr = exx + eyy;
    let s = if shrinkage { mat.shrinkage_stress[i] } else { 0.0 };
    let t = match (&mat.eigenstress, shrinkage) {
        (Some(t), true) => t[i],
        _ => [0.0; 3],
    };
    [e.lambda * tr + 2.0 * e.mu * exx + s + t[0], e.lambda * tr + 2.0 * e.mu * eyy + s + t[1], 2.0 * e.mu * exy + t[2]]
}

/// The components of particle i of a structure-of-arrays field.
#[inline(always)]
fn get<const K: usize>(field: &[Vec<f64>; K], i: usize) -> [f64; K] {
    std::array::from_fn(|f| field[f][i])
}

/// Sets the components of particle i of a structure-of-arrays field.
#[inline(always)]
fn set<const K: usize>(field: &mut [Vec<f64>; K], i: usize, value: [f64; K]) {
    for (component, v) in field.iter_mut().zip(value) {
        component[i] = v;
    }
}

/// Splits a per-pair array into the mutable slices of each particle's pairs.
fn split_rows<'a, T>(data: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    let mut rows = Vec::with_capacity(offsets.len() - 1);
    let mut rest = data;
    for w in offsets.windows(2) {
        let (row, tail) = rest.split_at_mut(w[1] - w[0]);
        rows.push(row);
        rest = tail;
    }
    rows
}
