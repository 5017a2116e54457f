//! Exact reference solutions (SPEC §10) for validating the solver.

use std::f64::consts::PI;

/// The first `n` positive roots of J0, by McMahon's asymptotic guess refined with Newton
/// (J0' = −J1).
pub fn bessel_j0_roots(n: usize) -> Vec<f64> {
    (1..=n)
        .map(|k| {
            let b = (k as f64 - 0.25) * PI;
            let mut x = b + 1.0 / (8.0 * b) - 124.0 / (3.0 * (8.0 * b).powi(3));
            for _ in 0..50 {
                let step = libm::j0(x) / -libm::j1(x);
                x -= step;
                if step.abs() < 1e-15 * x {
                    break;
                }
            }
            x
        })
        .collect()
}

/// Humidity in a homogeneous disk of radius R whose surface is held at h_b from t = 0
/// (Crank, *The Mathematics of Diffusion*; SPEC §10.1), as a function of the Fourier number
/// τ = D t / R². Series terms are kept until exp(−β² τ) drops below 1e-17.
#[derive(Clone, Debug)]
pub struct DiskDrying {
    pub h0: f64,
    pub h_boundary: f64,
    roots: Vec<f64>,
    j1_at_roots: Vec<f64>,
}

impl DiskDrying {
    /// Accurate for τ ≥ `tau_min`.
    pub fn new(h0: f64, h_boundary: f64, tau_min: f64) -> Self {
        let beta_max = (40.0 / tau_min.max(1e-8)).sqrt();
        let n = ((beta_max / PI) as usize + 2).max(8);
        let roots = bessel_j0_roots(n);
        let j1_at_roots = roots.iter().map(|&b| libm::j1(b)).collect();
        DiskDrying { h0, h_boundary, roots, j1_at_roots }
    }

    /// h at radius fraction ρ = r/R ∈ [0, 1] and Fourier number τ.
    pub fn humidity(&self, rho: f64, tau: f64) -> f64 {
        if rho >= 1.0 {
            return self.h_boundary;
        }
        let mut s = 0.0;
        for (b, j1) in self.roots.iter().zip(&self.j1_at_roots) {
            let decay = (-b * b * tau).exp();
            if decay < 1e-17 {
                break;
            }
            s += 2.0 / (b * j1) * libm::j0(b * rho) * decay;
        }
        self.h_boundary + (self.h0 - self.h_boundary) * s
    }

    /// Mean humidity over the disk at τ.
    pub fn mean_humidity(&self, tau: f64) -> f64 {
        let s: f64 = self.roots.iter().map(|b| 4.0 / (b * b) * (-b * b * tau).exp()).sum();
        // The mean series converges slowly at small τ; the tail Σ 4/β² over the remaining
        // roots is bounded, and at τ ≥ tau_min it is multiplied by a negligible exponential.
        self.h_boundary + (self.h0 - self.h_boundary) * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_j0() {
        let r = bessel_j0_roots(4);
        for (got, want) in r.iter().zip([2.404825557695773, 5.520078110286311, 8.653727912911013, 11.791534439014281]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn disk_solution_limits() {
        let d = DiskDrying::new(1.0, 0.45, 1e-3);
        // Early on the centre has not felt the surface; the mean is near h0.
        assert!((d.humidity(0.0, 1e-3) - 1.0).abs() < 1e-12);
        // Σ 4/β² = 1, so the mean at τ → 0 tends to h0.
        assert!((d.mean_humidity(1e-3) - 1.0).abs() < 0.1);
        // Late: one mode, h − h_b ≈ (h0 − h_b)·2/(β1 J1(β1))·J0(β1 ρ)·exp(−β1² τ).
        let b1 = 2.404825557695773;
        let one_mode = 0.45 + 0.55 * 2.0 / (b1 * libm::j1(b1)) * (-b1 * b1).exp();
        assert!((d.humidity(0.0, 1.0) - one_mode).abs() < 1e-6);
        // The mean equals the area integral of the profile.
        let n = 4000;
        let tau = 0.05;
        let integral: f64 = (0..n)
            .map(|k| {
                let rho = (k as f64 + 0.5) / n as f64;
                2.0 * rho * d.humidity(rho, tau) / n as f64
            })
            .sum();
        assert!((integral - d.mean_humidity(tau)).abs() < 1e-6, "{integral} vs {}", d.mean_humidity(tau));
    }
}
