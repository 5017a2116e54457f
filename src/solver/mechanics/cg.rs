//! The default equilibrium solver: conjugate gradients on the total-Lagrangian operator
//! (docs/model.md §6), preconditioned by block-Jacobi plus the rigid-block coarse space of
//! [`super::coarse`]. The symmetric positive semi-definite K u = f_s of the energy Π is what
//! makes CG apply; its null space (the rigid modes) is removed after each solve.

use rayon::prelude::*;

use super::coarse::Coarse;
use super::{CoarseSpace, EquilibriumSolver, MechanicsOptions, Model, SolveReport, Terms};
use crate::solver::linalg;

/// Smallest block side of the coarse space, in spacings (see [`Coarse::new`]).
const MIN_COARSE_SIDE: usize = 6;

/// After failures the coarse matrix is stale but still a valid (SPD) preconditioner, and was
/// measured nearly as good: it is rebuilt only once a solve needs this many times the
/// iterations of the first solve after it was built …
const COARSE_LOST_GRIP: usize = 2;
/// … (counting at least this many iterations for that first solve) …
const COARSE_BASELINE_FLOOR: usize = 10;
/// … or after this many solves.
const COARSE_MAX_AGE: usize = 50;

/// Conjugate gradients with the two-level preconditioner, and the preconditioner's bookkeeping.
pub(super) struct ConjugateGradient {
    tolerance: f64,
    coarse_blocks: usize,
    coarse_space: CoarseSpace,
    coarse: Option<Coarse>,
    /// K changed (particles failed) since the coarse matrix was built.
    coarse_stale: bool,
    /// Solves since the coarse matrix was built, and the iterations of the first of them.
    solves_since_coarse: usize,
    coarse_baseline_iterations: usize,
    last_iterations: usize,
}

impl ConjugateGradient {
    pub(super) fn new(options: &MechanicsOptions) -> Self {
        ConjugateGradient {
            tolerance: options.tolerance,
            coarse_blocks: options.coarse_blocks,
            coarse_space: options.coarse_space,
            coarse: None,
            coarse_stale: true,
            solves_since_coarse: 0,
            coarse_baseline_iterations: 0,
            last_iterations: 0,
        }
    }

    /// Builds (or refreshes) the coarse space when it is missing or has lost its grip.
    fn refresh_coarse(&mut self, model: &Model) {
        let lost_grip =
            self.last_iterations > COARSE_LOST_GRIP * self.coarse_baseline_iterations.max(COARSE_BASELINE_FLOOR);
        let refresh =
            self.coarse.is_none() || (self.coarse_stale && (lost_grip || self.solves_since_coarse >= COARSE_MAX_AGE));
        if self.coarse_blocks > 0 && refresh {
            let topo = &model.topo;
            let across = 2.0 * topo.pos.iter().map(|p| p[0].abs()).fold(0.0, f64::max) / topo.dx;
            let side = (across / self.coarse_blocks as f64).ceil() as usize;
            // Split anew: the blocks that cracks cut since the last build.
            let stiffness = (self.coarse_space == CoarseSpace::CrackAware).then_some(&model.stiffness[..]);
            let mut c = Coarse::new(topo, side, MIN_COARSE_SIDE, stiffness);
            c.assemble(topo, &model.mat, &model.tl);
            self.coarse = Some(c);
            self.coarse_stale = false;
            self.solves_since_coarse = 0;
        }
    }
}

impl EquilibriumSolver for ConjugateGradient {
    fn solve(
        &mut self,
        model: &Model,
        u: &mut [[f64; 2]],
        stress: &mut Vec<[f64; 3]>,
        max_iterations: usize,
    ) -> SolveReport {
        self.refresh_coarse(model);
        let fresh = self.solves_since_coarse == 0;
        self.solves_since_coarse += 1;
        let coarse = self.coarse.as_ref();
        let (topo, mat, tl) = (&model.topo, &model.mat, &model.tl);
        let n = topo.n;
        let zero = vec![[0.0; 2]; n];
        let mut load = vec![[0.0; 2]; n];
        tl.apply(topo, mat, &zero, Terms::WithShrinkage, &mut load);
        let mut b: Vec<f64> = load.iter().flat_map(|v| [-v[0], -v[1]]).collect();
        // Grips: their components are held at zero, so CG works in the free components only
        // (residual, search directions and preconditioned residual projected).
        let fixed: Option<&[bool]> = model.fixed.as_deref().map(|f| f.as_flattened());
        let project = |v: &mut [f64]| {
            if let Some(f) = fixed {
                v.par_iter_mut().zip(f.par_iter()).with_min_len(1024).for_each(|(x, &held)| {
                    if held {
                        *x = 0.0;
                    }
                });
            }
        };
        project(&mut b);
        let b_norm = linalg::dot(&b, &b).sqrt();
        let mut x: Vec<f64> =
            if b_norm == 0.0 { vec![0.0; 2 * n] } else { u.iter().flat_map(|v| [v[0], v[1]]).collect() };
        project(&mut x);
        let report = if b_norm == 0.0 {
            linalg::CgReport { iterations: 0, residual: 0.0, converged: true }
        } else {
            // Block-Jacobi: the inverse of each 2×2 diagonal block.
            let inv: Vec<[f64; 3]> = tl
                .diag
                .iter()
                .map(|d| {
                    let det = d[0] * d[2] - d[1] * d[1];
                    [d[2] / det, -d[1] / det, d[0] / det]
                })
                .collect();
            let apply = |p: &[f64], out: &mut [f64]| {
                tl.apply(topo, mat, bytemuck::cast_slice(p), Terms::Stiffness, bytemuck::cast_slice_mut(out));
                project(out);
            };
            let precondition_free = |r: &[f64], z: &mut [f64]| match coarse {
                Some(c) => c.precondition(&inv, bytemuck::cast_slice(r), bytemuck::cast_slice_mut(z)),
                None => z.par_chunks_mut(2).zip(r.par_chunks(2)).zip(inv.par_iter()).with_min_len(1024).for_each(
                    |((zc, rc), m)| {
                        zc[0] = m[0] * rc[0] + m[1] * rc[1];
                        zc[1] = m[1] * rc[0] + m[2] * rc[1];
                    },
                ),
            };
            let precondition = |r: &[f64], z: &mut [f64]| {
                precondition_free(r, z);
                project(z);
            };
            linalg::pcg_with(apply, precondition, &b, &mut x, self.tolerance * b_norm, max_iterations)
        };
        for (i, v) in u.iter_mut().enumerate() {
            *v = [x[2 * i], x[2 * i + 1]];
        }
        self.last_iterations = report.iterations;
        if fresh {
            self.coarse_baseline_iterations = report.iterations;
        }
        model.remove_rigid_motion(u);
        *stress = tl.stresses(topo, mat, u);
        SolveReport {
            iterations: report.iterations,
            relative_residual: if b_norm > 0.0 { report.residual / b_norm } else { 0.0 },
            kinetic_energy: 0.0,
            converged: report.converged,
            axial_corrections: 0,
        }
    }

    fn on_failure(&mut self, _model: &Model, _failed: &[usize]) {
        self.coarse_stale = true;
    }
}
