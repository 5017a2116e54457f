//! Exact reference solutions (docs/model.md §10) for validating the solver.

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
/// (Crank, *The Mathematics of Diffusion*; docs/model.md §10.1), as a function of the Fourier number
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

/// In-plane stresses in a homogeneous disk of radius R with a radial eigenstrain ε*(r), plane
/// strain, traction-free surface (Timoshenko & Goodier; docs/model.md §10.3), with E' = E/(1 − ν):
/// σ_r = E' [ (1/R²) ∫₀ᴿ ε* r dr − (1/r²) ∫₀ʳ ε* r dr ],
/// σ_θ = E' [ (1/R²) ∫₀ᴿ ε* r dr + (1/r²) ∫₀ʳ ε* r dr − ε* ].
/// The integrals are tabulated once on a fine grid (Simpson's rule per cell).
#[derive(Clone, Debug)]
pub struct RadialStress {
    radius: f64,
    e_prime: f64,
    /// ε* at the grid nodes and the running integral ∫₀ʳ ε* r dr.
    eigenstrain: Vec<f64>,
    cumulative: Vec<f64>,
}

impl RadialStress {
    pub fn new(radius: f64, youngs_modulus: f64, poisson_ratio: f64, eigenstrain: impl Fn(f64) -> f64) -> Self {
        let n = 20_000;
        let dr = radius / n as f64;
        let mut cumulative = vec![0.0; n + 1];
        let f = |r: f64| eigenstrain(r) * r;
        for k in 0..n {
            let (a, b) = (k as f64 * dr, (k + 1) as f64 * dr);
            cumulative[k + 1] = cumulative[k] + dr / 6.0 * (f(a) + 4.0 * f(0.5 * (a + b)) + f(b));
        }
        let eigenstrain = (0..=n).map(|k| eigenstrain(k as f64 * dr)).collect();
        RadialStress { radius, e_prime: youngs_modulus / (1.0 - poisson_ratio), eigenstrain, cumulative }
    }

    fn interpolate(table: &[f64], radius: f64, r: f64) -> f64 {
        let n = table.len() - 1;
        let x = (r / radius * n as f64).clamp(0.0, n as f64);
        let k = (x.floor() as usize).min(n - 1);
        let f = x - k as f64;
        table[k] * (1.0 - f) + table[k + 1] * f
    }

    /// (σ_r, σ_θ) at radius r (Pa).
    pub fn stress(&self, r: f64) -> (f64, f64) {
        let total = self.cumulative[self.cumulative.len() - 1] / (self.radius * self.radius);
        let eps = Self::interpolate(&self.eigenstrain, self.radius, r);
        // (1/r²) ∫₀ʳ ε* r dr → ε*(0)/2 as r → 0.
        let inner = if r < 1e-3 * self.radius {
            0.5 * eps
        } else {
            Self::interpolate(&self.cumulative, self.radius, r) / (r * r)
        };
        (self.e_prime * (total - inner), self.e_prime * (total + inner - eps))
    }
}

#[cfg(test)]
mod stress_tests {
    use super::*;

    /// A uniform eigenstrain gives no stress; a linear-in-r² one matches the closed form.
    #[test]
    fn radial_stress_closed_forms() {
        let uniform = RadialStress::new(1.0, 1.0, 0.0, |_| -1e-3);
        for r in [0.0, 0.3, 0.9, 1.0] {
            let (sr, st) = uniform.stress(r);
            assert!(sr.abs() < 1e-12 && st.abs() < 1e-12);
        }
        // ε* = r²: ∫₀ʳ ε* r dr = r⁴/4, so σ_r = E'(1/4 − r²/4), σ_θ = E'(1/4 + r²/4 − r²).
        let quad = RadialStress::new(1.0, 2.0, 0.5, |r| r * r);
        for r in [0.2, 0.5, 0.8, 1.0] {
            let (sr, st) = quad.stress(r);
            assert!((sr - 4.0 * (0.25 - r * r / 4.0)).abs() < 1e-6, "{r}: {sr}");
            assert!((st - 4.0 * (0.25 + r * r / 4.0 - r * r)).abs() < 1e-6, "{r}: {st}");
        }
    }
}
