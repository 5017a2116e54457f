//! Small parallel vector kernels and a preconditioned conjugate-gradient solver.
//!
//! Reductions are summed in fixed-size chunks and then in order, so results do not depend on
//! the number of threads: the same preset gives the same numbers on every machine.

use rayon::prelude::*;

/// Work unit of the parallel loops; large enough to amortise scheduling, small enough to
/// balance two cores on 31k particles.
pub const CHUNK: usize = 2048;

/// Σ a_i b_i, deterministic.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let partial: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(ca, cb)| ca.iter().zip(cb).map(|(x, y)| x * y).sum::<f64>())
        .collect();
    partial.iter().sum()
}

/// Outcome of a linear solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CgReport {
    pub iterations: usize,
    /// Final ‖r‖₂.
    pub residual: f64,
    pub converged: bool,
}

/// Solves M x = b for symmetric positive definite M by Jacobi-preconditioned CG, starting
/// from the given `x` (warm start). Stops when ‖b − M x‖₂ ≤ `tolerance`.
///
/// `apply(p, out)` writes M p into `out`; `inv_diag` is 1 / diag(M).
pub fn pcg(
    apply: impl Fn(&[f64], &mut [f64]),
    inv_diag: &[f64],
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
) -> CgReport {
    let precondition = |r: &[f64], z: &mut [f64]| {
        z.par_chunks_mut(CHUNK).zip(r.par_chunks(CHUNK)).zip(inv_diag.par_chunks(CHUNK)).for_each(|((zc, rc), dc)| {
            for k in 0..zc.len() {
                zc[k] = rc[k] * dc[k];
            }
        });
    };
    pcg_with(apply, precondition, b, x, tolerance, max_iterations)
}

/// Preconditioned CG with a general symmetric positive definite preconditioner
/// `precondition(r, z)`: z = P⁻¹ r.
pub fn pcg_with(
    apply: impl Fn(&[f64], &mut [f64]),
    precondition: impl Fn(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
) -> CgReport {
    let n = b.len();
    let mut r = vec![0.0; n];
    apply(x, &mut r);
    r.par_iter_mut().zip(b.par_iter()).for_each(|(ri, bi)| *ri = bi - *ri);
    let mut z = vec![0.0; n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut residual = dot(&r, &r).sqrt();
    let mut iterations = 0;
    while residual > tolerance && iterations < max_iterations {
        apply(&p, &mut q);
        let pq = dot(&p, &q);
        if pq <= 0.0 || !pq.is_finite() {
            // Not positive definite along p (or a NaN): stop and report non-convergence.
            break;
        }
        let alpha = rz / pq;
        // The updates and the new residual norm in one pass (summed per chunk, then in order,
        // as in `dot`).
        let r2: Vec<f64> = x
            .par_chunks_mut(CHUNK)
            .zip(r.par_chunks_mut(CHUNK))
            .zip(p.par_chunks(CHUNK).zip(q.par_chunks(CHUNK)))
            .map(|((xc, rc), (pc, qc))| {
                let mut sum = 0.0;
                for k in 0..xc.len() {
                    xc[k] += alpha * pc[k];
                    rc[k] -= alpha * qc[k];
                    sum += rc[k] * rc[k];
                }
                sum
            })
            .collect();
        iterations += 1;
        residual = r2.iter().sum::<f64>().sqrt();
        precondition(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut().zip(z.par_iter()).for_each(|(pi, zi)| *pi = zi + beta * *pi);
    }
    CgReport { iterations, residual, converged: residual <= tolerance }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CG solves a 1D Laplacian plus identity to the requested residual.
    #[test]
    fn solves_tridiagonal_system() {
        let n = 500;
        let apply = |p: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let left = if i > 0 { p[i - 1] } else { 0.0 };
                let right = if i + 1 < n { p[i + 1] } else { 0.0 };
                out[i] = 3.0 * p[i] - left - right;
            }
        };
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
        let mut b = vec![0.0; n];
        apply(&exact, &mut b);
        let inv_diag = vec![1.0 / 3.0; n];
        let mut x = vec![0.0; n];
        let report = pcg(apply, &inv_diag, &b, &mut x, 1e-12, 1000);
        assert!(report.converged, "{report:?}");
        let err = x.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-10, "max error {err}");
    }
}
