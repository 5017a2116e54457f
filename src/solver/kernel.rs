//! SPH smoothing kernels in 2D (seed §2.1; docs/model.md §1).
//!
//! Both kernels have compact support `2h`. The default is Wendland C2 with `h = 1.3·dx`
//! (docs/model.md §1, assumed); the cubic spline is kept for the accuracy study (docs/model.md §11).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// η²/h² of the regulariser 1/(r² + η²) in the pair operators that divide by r² (the
/// single-pass Laplacian, the artificial viscosity), against the singularity at r → 0
/// (Monaghan 1992): η² = 0.01 h².
pub const SINGULARITY_REGULARISER: f64 = 0.01;

/// Which kernel function to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Wendland C2: `W = σ (1 − q/2)⁴ (2q + 1)`, `σ = 7 / (4π h²)`.
    WendlandC2,
    /// M4 cubic B-spline: `σ = 10 / (7π h²)`.
    CubicSpline,
}

impl KernelKind {
    /// All kernels (the tests check each).
    pub const ALL: [KernelKind; 2] = [KernelKind::WendlandC2, KernelKind::CubicSpline];
}

/// A kernel with a fixed smoothing length `h` (metres).
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    kind: KernelKind,
    h: f64,
    sigma: f64,
}

impl Kernel {
    pub fn new(kind: KernelKind, h: f64) -> Self {
        let sigma = match kind {
            KernelKind::WendlandC2 => 7.0 / (4.0 * PI * h * h),
            KernelKind::CubicSpline => 10.0 / (7.0 * PI * h * h),
        };
        Kernel { kind, h, sigma }
    }

    /// Smoothing length h (m).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Radius of the compact support, `2h` (m).
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r), in 1/m².
    pub fn value(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::WendlandC2 => {
                let a = 1.0 - 0.5 * q;
                self.sigma * a * a * a * a * (2.0 * q + 1.0)
            }
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    self.sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
                } else {
                    let b = 2.0 - q;
                    self.sigma * 0.25 * b * b * b
                }
            }
        }
    }

    /// dW/dr, in 1/m³ (≤ 0 on the support).
    pub fn derivative(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        let d_dq = match self.kind {
            // d/dq [(1 − q/2)⁴ (2q + 1)] = −5 q (1 − q/2)³
            KernelKind::WendlandC2 => {
                let a = 1.0 - 0.5 * q;
                -5.0 * q * a * a * a
            }
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    -3.0 * q + 2.25 * q * q
                } else {
                    let b = 2.0 - q;
                    -0.75 * b * b
                }
            }
        };
        self.sigma * d_dq / self.h
    }

    /// ∇_i W_ij for the separation `r_ij = x_i − x_j` (1/m³ · m / m).
    pub fn gradient(&self, rx: f64, ry: f64) -> (f64, f64) {
        let r = (rx * rx + ry * ry).sqrt();
        if r <= 0.0 {
            return (0.0, 0.0);
        }
        let f = self.derivative(r) / r;
        (f * rx, f * ry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ W dA = 1, checked by a fine radial quadrature.
    #[test]
    fn kernels_are_normalised() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 1.0);
            let n = 200_000;
            let dr = 2.0 / n as f64;
            let integral: f64 = (0..n)
                .map(|i| {
                    let r = (i as f64 + 0.5) * dr;
                    2.0 * PI * r * k.value(r) * dr
                })
                .sum();
            assert!((integral - 1.0).abs() < 1e-6, "{kind:?}: {integral}");
        }
    }

    /// The analytic derivative matches a central difference.
    #[test]
    fn derivative_matches_finite_difference() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 0.7);
            for i in 1..40 {
                let r = i as f64 * 0.035;
                let eps = 1e-6;
                let fd = (k.value(r + eps) - k.value(r - eps)) / (2.0 * eps);
                let an = k.derivative(r);
                assert!((fd - an).abs() < 1e-5 * (1.0 + an.abs()), "{kind:?} r={r}: {fd} vs {an}");
            }
            assert_eq!(k.value(1.4), 0.0);
            assert_eq!(k.derivative(1.4), 0.0);
        }
    }
}
