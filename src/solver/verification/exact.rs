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

/// Humidity in a homogeneous disk that exchanges moisture through its surface,
/// −D ∂h/∂n = f (h − h_env), from a uniform h0 (Crank, *The Mathematics of Diffusion*, §5.3;
/// docs/model.md §10.4): (h − h_env)/(h0 − h_env) = Σ 2 Bi J0(β ρ) / ((β² + Bi²) J0(β)) e^(−β² τ),
/// the β the roots of β J1(β) = Bi J0(β), Bi = f R / D.
#[derive(Clone, Debug)]
pub struct DiskExchange {
    pub h0: f64,
    pub h_env: f64,
    pub biot: f64,
    roots: Vec<f64>,
}

impl DiskExchange {
    /// Accurate for τ ≥ `tau_min`.
    pub fn new(h0: f64, h_env: f64, biot: f64, tau_min: f64) -> Self {
        let beta_max = (40.0 / tau_min.max(1e-8)).sqrt();
        let n = ((beta_max / PI) as usize + 2).max(8);
        // The n-th root lies between the (n−1)-th root of J1 and the n-th of J0, inside
        // ((n − 1)π, nπ); f(β) = β J1 − Bi J0 changes sign once there.
        let f = |b: f64| b * libm::j1(b) - biot * libm::j0(b);
        let roots = (1..=n)
            .map(|k| {
                let (mut lo, mut hi) = ((k as f64 - 1.0) * PI + 1e-12, k as f64 * PI);
                if k > 1 {
                    // Start from J1's root, where f = −Bi J0 has the sign opposite to f at J0's.
                    lo = bessel_j1_root(k - 1);
                    hi = bessel_j0_roots(k)[k - 1];
                }
                let f_lo = f(lo);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if f(mid).signum() == f_lo.signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            })
            .collect();
        DiskExchange { h0, h_env, biot, roots }
    }

    /// The roots β_n of β J1(β) = Bi J0(β) in use.
    pub fn roots(&self) -> &[f64] {
        &self.roots
    }

    /// h at radius fraction ρ ∈ [0, 1] and Fourier number τ = D t / R².
    pub fn humidity(&self, rho: f64, tau: f64) -> f64 {
        let bi = self.biot;
        let s: f64 = self
            .roots
            .iter()
            .map(|&b| 2.0 * bi * libm::j0(b * rho) / ((b * b + bi * bi) * libm::j0(b)) * (-b * b * tau).exp())
            .sum();
        self.h_env + (self.h0 - self.h_env) * s
    }

    /// Mean humidity over the disk at τ: Σ 4 Bi² / (β² (β² + Bi²)) e^(−β² τ).
    pub fn mean_humidity(&self, tau: f64) -> f64 {
        let bi = self.biot;
        let s: f64 =
            self.roots.iter().map(|&b| 4.0 * bi * bi / (b * b * (b * b + bi * bi)) * (-b * b * tau).exp()).sum();
        self.h_env + (self.h0 - self.h_env) * s
    }
}

/// The periodic state of a homogeneous disk whose surface humidity oscillates as A cos ωt
/// (docs/model.md §10.5): A Re[I0(κ r) / I0(κ R) e^(iωt)], κ = √(iω/D), the modified Bessel
/// function I0 of a complex argument summed as its power series. Far below the surface and for
/// R ≫ δ = √(2D/ω) its amplitude is the half-space's e^(−x/δ) times about √(R/r).
#[derive(Clone, Copy, Debug)]
pub struct TidalDisk {
    /// ω R² / D: the squared modulus of κ R.
    s: f64,
    delta_m: f64,
}

impl TidalDisk {
    pub fn new(radius_m: f64, d_m2_per_s: f64, period_s: f64) -> Self {
        let omega = 2.0 * PI / period_s;
        TidalDisk { s: omega * radius_m * radius_m / d_m2_per_s, delta_m: (2.0 * d_m2_per_s / omega).sqrt() }
    }

    /// δ = √(2D/ω) = √(D T/π) (m).
    pub fn penetration_depth_m(&self) -> f64 {
        self.delta_m
    }

    /// |I0(κ r)| / |I0(κ R)| at ρ = r/R: the amplitude there over the surface's.
    pub fn amplitude_ratio(&self, rho: f64) -> f64 {
        let at = |rho: f64| {
            // I0(z) = Σ (z²/4)^k / (k!)², z² = i s ρ²: each term is the last times i q / k².
            let q = self.s * rho * rho / 4.0;
            let (mut re, mut im) = (1.0, 0.0);
            let (mut term_re, mut term_im) = (1.0f64, 0.0f64);
            for k in 1..2000 {
                let k2 = (k * k) as f64;
                // (a + ib) · i q / k² = (−b q + i a q) / k²
                let (a, b) = (term_re, term_im);
                term_re = -b * q / k2;
                term_im = a * q / k2;
                re += term_re;
                im += term_im;
                if term_re.hypot(term_im) < 1e-17 * re.hypot(im) {
                    break;
                }
            }
            re.hypot(im)
        };
        at(rho) / at(1.0)
    }
}

/// The k-th positive root of J1, by McMahon's guess refined with Newton (J1' = J0 − J1/x).
fn bessel_j1_root(k: usize) -> f64 {
    let b = (k as f64 + 0.25) * PI;
    let mut x = b - 3.0 / (8.0 * b);
    for _ in 0..50 {
        let step = libm::j1(x) / (libm::j0(x) - libm::j1(x) / x);
        x -= step;
        if step.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exchange_series_meets_its_surface_condition_and_tends_to_the_held_surface() {
        for bi in [1.0, 10.0, 100.0] {
            let e = DiskExchange::new(1.0, 0.5, bi, 1e-3);
            for &b in e.roots() {
                let residual = b * libm::j1(b) - bi * libm::j0(b);
                assert!(residual.abs() < 1e-9 * (1.0 + bi), "Bi = {bi}: root {b}, residual {residual}");
            }
            // −∂h/∂ρ = Bi (h − h_env) at ρ = 1, by a central difference.
            let (tau, d) = (0.05, 1e-5);
            let slope = (e.humidity(1.0 + d, tau) - e.humidity(1.0 - d, tau)) / (2.0 * d);
            let robin = bi * (e.humidity(1.0, tau) - 0.5);
            assert!((slope + robin).abs() < 1e-5 * robin.abs().max(1e-3), "Bi = {bi}: {slope} vs {robin}");
            // At t = 0 the series gives h0 inside.
            assert!((e.humidity(0.3, 1e-3) - 1.0).abs() < 1e-3);
        }
        // A large Bi is the held surface.
        let (robin, held) = (DiskExchange::new(1.0, 0.5, 1e7, 1e-3), DiskDrying::new(1.0, 0.5, 1e-3));
        for rho in [0.0, 0.5, 0.9] {
            assert!((robin.humidity(rho, 0.05) - held.humidity(rho, 0.05)).abs() < 1e-5);
        }
        assert!((robin.mean_humidity(0.05) - held.mean_humidity(0.05)).abs() < 1e-5);
    }

    #[test]
    fn the_tidal_disk_decays_as_the_half_space_far_from_its_centre() {
        // R = 50 mm, D = 4e-10 m²/s, T = 12.42 h: δ = 2.39 mm.
        let t = TidalDisk::new(0.05, 4e-10, 12.42 * 3600.0);
        assert!((t.penetration_depth_m() - 2.386e-3).abs() < 1e-6, "{}", t.penetration_depth_m());
        assert!((t.amplitude_ratio(1.0) - 1.0).abs() < 1e-12);
        for depths in [1.0, 2.0, 3.0] {
            let x = depths * t.penetration_depth_m();
            let rho = 1.0 - x / 0.05;
            let half_space = (-x / t.penetration_depth_m()).exp();
            // The curvature's √(R/r), to within its own next order.
            let ratio = t.amplitude_ratio(rho) / half_space;
            assert!((ratio - rho.powf(-0.5)).abs() < 0.01, "{depths} δ: {ratio} against {}", rho.powf(-0.5));
        }
        // At the centre, 1/|I0(κR)| ≈ √(2π R/δ) e^(−R/δ) ≈ 10⁻⁸: the tide does not reach it.
        let centre = t.amplitude_ratio(0.0);
        assert!(centre > 1e-9 && centre < 1e-7, "{centre}");
    }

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
///
/// The axial stress (docs/model.md §6.1): in plane strain σ_z = ν (σ_r + σ_θ) − E ε*; in
/// generalised plane strain with zero axial force the section shortens by the mean ε*, and
/// σ_z = E' [ (2/R²) ∫₀ᴿ ε* r dr − ε* ] (Timoshenko & Goodier §152, a long cylinder with free
/// ends; σ_z = σ_r + σ_θ).
#[derive(Clone, Debug)]
pub struct RadialStress {
    radius: f64,
    youngs: f64,
    poisson: f64,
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
        RadialStress {
            radius,
            youngs: youngs_modulus,
            poisson: poisson_ratio,
            e_prime: youngs_modulus / (1.0 - poisson_ratio),
            eigenstrain,
            cumulative,
        }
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

    /// σ_z at radius r (Pa): with the axis held (plane strain, `free_axis` false) or free to
    /// shorten with zero axial force (generalised plane strain).
    pub fn axial(&self, r: f64, free_axis: bool) -> f64 {
        let eps = Self::interpolate(&self.eigenstrain, self.radius, r);
        if free_axis {
            let total = self.cumulative[self.cumulative.len() - 1] / (self.radius * self.radius);
            self.e_prime * (2.0 * total - eps)
        } else {
            let (sr, st) = self.stress(r);
            self.poisson * (sr + st) - self.youngs * eps
        }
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
            // Held, the axis carries −E ε*; free, nothing.
            assert!((uniform.axial(r, false) - 1e-3).abs() < 1e-12 && uniform.axial(r, true).abs() < 1e-12);
        }
        // ε* = r²: ∫₀ʳ ε* r dr = r⁴/4, so σ_r = E'(1/4 − r²/4), σ_θ = E'(1/4 + r²/4 − r²).
        let quad = RadialStress::new(1.0, 2.0, 0.5, |r| r * r);
        for r in [0.2, 0.5, 0.8, 1.0] {
            let (sr, st) = quad.stress(r);
            assert!((sr - 4.0 * (0.25 - r * r / 4.0)).abs() < 1e-6, "{r}: {sr}");
            assert!((st - 4.0 * (0.25 + r * r / 4.0 - r * r)).abs() < 1e-6, "{r}: {st}");
            // Free axis: σ_z = σ_r + σ_θ = E'(1/2 − r²).
            assert!((quad.axial(r, true) - (sr + st)).abs() < 1e-6, "{r}");
            assert!((quad.axial(r, true) - 4.0 * (0.5 - r * r)).abs() < 1e-6, "{r}");
        }
    }
}
