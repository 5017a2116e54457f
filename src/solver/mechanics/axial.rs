//! The axial strain of generalised plane strain (docs/model.md §6.1).
//!
//! A slice of a long pile may shorten and bend as a whole: ε_zz = ε₀ + κ_x (x − x_c) + κ_y (y − y_c),
//! with zero axial force and zero bending moments over the section. In-plane, ε_zz enters the
//! stress as one more isotropic eigenstress λ ε_zz, so each in-plane solve stays the symmetric
//! positive definite one of plane strain; the three coefficients are found by a fixed point
//! around it, σ_zz = ν (σ_xx + σ_yy) + E (ε_zz + ε_s) (ε_s the free shrinkage, contraction positive).
//!
//! The fixed point's matrix S = Σ V E b bᵀ (b = [1, (x − x_c)/L, (y − y_c)/L]) is the exact Schur
//! complement of a homogeneous free body (a uniform or linear ε_zz leaves it free of in-plane
//! stress, so σ_zz responds with E): there one correction gives the answer; stiffer aggregates
//! and cracks make it contract instead (measured in the tests).

use super::Elastic;

/// Young's modulus and Poisson's ratio of Lamé constants (0, 0 for a particle with none).
pub(super) fn youngs_and_poisson(e: &Elastic) -> (f64, f64) {
    let sum = e.lambda + e.mu;
    if sum <= 0.0 {
        return (0.0, 0.0);
    }
    (e.mu * (3.0 * e.lambda + 2.0 * e.mu) / sum, e.lambda / (2.0 * sum))
}

/// σ_zz (Pa) of a particle with (damaged) elastic constants `e`, in-plane stress `s` and axial
/// strain `axial`, under its eigenstresses (isotropic in-plane, in-plane tensor, axial): the
/// in-plane strain's trace is read back from the stress, σ_zz = λ (tr ε + ε_zz) + 2μ ε_zz + σ*_zz.
/// With the shrinkage alone (σ_s I in-plane, σ_s along z) this is ν (σ_xx + σ_yy) + E (ε_zz + ε_s).
pub(super) fn stress_zz(e: &Elastic, s: [f64; 3], axial: f64, (iso, tensor, zz): (f64, [f64; 3], f64)) -> f64 {
    let sum = e.lambda + e.mu;
    if sum <= 0.0 {
        return 0.0;
    }
    let trace = (s[0] + s[1] - 2.0 * iso - tensor[0] - tensor[1]) / (2.0 * sum);
    e.lambda * (trace + axial) + 2.0 * e.mu * axial + zz
}

/// The plane ε_zz(x, y) of the section and what its fixed point needs.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct AxialPlane {
    /// Centroid of the section (m).
    centre: [f64; 2],
    /// Radius of gyration of the section (m): scales the curvatures so that the three
    /// coefficients and the three resultants are alike in size.
    length: f64,
    /// ε₀, κ_x L, κ_y L.
    pub(super) coefficients: [f64; 3],
}

/// The section's axial force and its two moments over L (N: V is a particle's area), the fixed
/// point's matrix, and the scale they are small against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Resultants {
    /// Σ V σ_zz b: the axial force and the two moments over L.
    pub(super) force: [f64; 3],
    /// Σ V E b bᵀ, row-major.
    pub(super) stiffness: [f64; 9],
    /// Σ V E |ε_zz| over the carrying particles plus the caller's reference for the shrinkage
    /// (Σ V E₀ |ε_s|): about the force the section would carry if its axial strain were held, the
    /// scale the force is small against.
    pub(super) scale: f64,
}

impl Resultants {
    /// Whether the force and moments are within `tolerance` of the scale.
    pub(super) fn balanced(&self, tolerance: f64) -> bool {
        let f = self.force;
        (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() <= tolerance * self.scale
    }

    /// The relative size of the out-of-balance force.
    pub(super) fn relative(&self) -> f64 {
        let f = self.force;
        if self.scale > 0.0 {
            (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() / self.scale
        } else {
            0.0
        }
    }
}

impl AxialPlane {
    /// The plane of a section with the particles at `pos`, starting flat (ε_zz = 0).
    pub(super) fn new(pos: &[[f64; 2]]) -> Self {
        let n = pos.len().max(1) as f64;
        let cx = pos.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = pos.iter().map(|p| p[1]).sum::<f64>() / n;
        let r2 = pos.iter().map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sum::<f64>() / n;
        AxialPlane { centre: [cx, cy], length: r2.sqrt().max(f64::MIN_POSITIVE), coefficients: [0.0; 3] }
    }

    fn basis(&self, p: [f64; 2]) -> [f64; 3] {
        [1.0, (p[0] - self.centre[0]) / self.length, (p[1] - self.centre[1]) / self.length]
    }

    /// ε_zz at the position p.
    pub(super) fn strain_at(&self, p: [f64; 2]) -> f64 {
        let b = self.basis(p);
        b[0] * self.coefficients[0] + b[1] * self.coefficients[1] + b[2] * self.coefficients[2]
    }

    /// The uniform part ε₀ and the curvatures κ_x, κ_y (1/m).
    pub(super) fn strain_and_curvatures(&self) -> [f64; 3] {
        let c = self.coefficients;
        [c[0], c[1] / self.length, c[2] / self.length]
    }

    /// The resultants of the axial stresses `szz` of the carrying particles (`carries`).
    pub(super) fn resultants(
        &self,
        pos: &[[f64; 2]],
        elastic: &[Elastic],
        carries: &[bool],
        szz: &[f64],
        shrinkage_reference: f64,
        volume: f64,
    ) -> Resultants {
        let mut r = Resultants { force: [0.0; 3], stiffness: [0.0; 9], scale: shrinkage_reference };
        for i in 0..pos.len() {
            if !carries[i] {
                continue;
            }
            let b = self.basis(pos[i]);
            let (youngs, _) = youngs_and_poisson(&elastic[i]);
            for k in 0..3 {
                r.force[k] += volume * szz[i] * b[k];
                for l in 0..3 {
                    r.stiffness[3 * k + l] += volume * youngs * b[k] * b[l];
                }
            }
            r.scale += volume * youngs * self.strain_at(pos[i]).abs();
        }
        r
    }

    /// One fixed-point correction: the coefficients move by −S⁻¹ (force). A singular S (no
    /// particle carries) leaves them.
    pub(super) fn correct(&mut self, r: &Resultants) {
        if let Some(d) = solve3(r.stiffness, r.force) {
            for k in 0..3 {
                self.coefficients[k] -= d[k];
            }
        }
    }
}

/// x with A x = b for a row-major 3×3 A, by Cramer's rule (`None` when A is singular).
fn solve3(a: [f64; 9], b: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: [f64; 9]| {
        m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6])
    };
    let det = det3(a);
    let size = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if det.is_nan() || det.abs() <= 1e-12 * size.powi(3) {
        return None;
    }
    let mut x = [0.0; 3];
    for (col, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for row in 0..3 {
            m[3 * row + col] = b[row];
        }
        *xc = det3(m) / det;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_by_three_solve_inverts_its_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0];
        let x = [0.3, -1.2, 2.5];
        let b = [0, 1, 2].map(|r| (0..3).map(|c| a[3 * r + c] * x[c]).sum::<f64>());
        let got = solve3(a, b).unwrap();
        for k in 0..3 {
            assert!((got[k] - x[k]).abs() < 1e-12, "{got:?}");
        }
        assert!(solve3([1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0], b).is_none());
    }

    /// A homogeneous free section under a uniform shrinkage: one correction gives σ_zz = 0
    /// (with the in-plane stress zero, as the in-plane solve would leave it).
    #[test]
    fn one_correction_balances_a_homogeneous_section() {
        let pos: Vec<[f64; 2]> = (0..100).map(|k| [(k % 10) as f64 * 1e-3, (k / 10) as f64 * 1e-3]).collect();
        let e = Elastic::new(25e9, 0.2);
        let elastic = vec![e; pos.len()];
        let carries = vec![true; pos.len()];
        // A shrinkage linear in x: compatible, so the free section takes it without stress.
        let shrinkage: Vec<f64> = pos.iter().map(|p| 1e-4 + 2e-3 * p[0]).collect();
        let mut plane = AxialPlane::new(&pos);
        // σ_zz = ν (σ_xx + σ_yy) + E (ε_zz + ε_s) with the in-plane stress zero.
        let szz = |plane: &AxialPlane| -> Vec<f64> {
            (0..pos.len())
                .map(|i| {
                    let s = 3.0 * e.bulk * shrinkage[i];
                    let iso = s + e.lambda * plane.strain_at(pos[i]);
                    stress_zz(&e, [0.0; 3], plane.strain_at(pos[i]), (iso, [0.0; 3], s))
                })
                .collect()
        };
        let reference: f64 = shrinkage.iter().map(|s| 1e-6 * 25e9 * s.abs()).sum();
        let r = plane.resultants(&pos, &elastic, &carries, &szz(&plane), reference, 1e-6);
        assert!(!r.balanced(1e-9));
        plane.correct(&r);
        for (i, s) in szz(&plane).iter().enumerate() {
            assert!(s.abs() < 1e-9 * 25e9 * shrinkage[i], "{i}: {s}");
        }
        let [e0, kx, ky] = plane.strain_and_curvatures();
        assert!((kx + 2e-3).abs() < 1e-12 && ky.abs() < 1e-12 && e0 < 0.0, "{e0} {kx} {ky}");
    }
}
