//! The scatter of the tensile strength (docs/model.md §7.7): a real mortar is not equally
//! strong everywhere, and it is its weakest spots that choose where a uniformly stressed body
//! (the restrained ring) cracks. The strength factor is 1 + cov·g(x), with g a stationary
//! Gaussian random field of zero mean, unit variance and the correlation exp(−r²/(2ℓ²)) over a
//! distance r, ℓ in mm. It is a function of the position in the scene, not of the particles, so
//! the same seed gives the same flaws at every dx and for every turn of the lattice.
//!
//! g is drawn by the spectral (random Fourier feature) method: the sum of M cosines with wave
//! vectors from the field's spectral density, N(0, I/ℓ²), and phases uniform on [0, 2π),
//! scaled by √(2/M): its covariance is exactly exp(−r²/(2ℓ²)) over the draws, and its values
//! are Gaussian to within the central limit of M terms.

use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rayon::prelude::*;

/// Cosines of the spectral sum: enough for the values to be Gaussian within a few per cent in
/// the tails the strength reads (3σ), cheap next to one equilibrium (M per particle).
const MODES: usize = 512;

/// The factor never falls below this share of the strength: a 0.1 per cent chance at the
/// largest scatter allowed (cov 0.3, 3σ below the mean), and a particle always has strength.
const MIN_FACTOR: f64 = 0.1;

/// The strength scatter of the cracking effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrengthScatter {
    /// Coefficient of variation of the strength (0: every particle has its phase's strength).
    pub cov: f64,
    /// Correlation length ℓ (m) of the field.
    pub correlation_m: f64,
}

impl StrengthScatter {
    /// No scatter: the strength of the phase everywhere.
    pub const NONE: StrengthScatter = StrengthScatter { cov: 0.0, correlation_m: 5e-3 };

    /// The strength factor at each position (x[i], y[i]) in m, drawn from `seed`.
    pub fn factors(&self, x: &[f64], y: &[f64], seed: u64) -> Vec<f64> {
        if self.cov == 0.0 {
            return vec![1.0; x.len()];
        }
        let field = gaussian_field(x, y, self.correlation_m, seed);
        field.iter().map(|g| (1.0 + self.cov * g).max(MIN_FACTOR)).collect()
    }
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut impl Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Values of a zero-mean, unit-variance Gaussian field with correlation exp(−r²/(2ℓ²)) at the
/// given positions (m), ℓ = `correlation_m`.
pub fn gaussian_field(x: &[f64], y: &[f64], correlation_m: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let modes: Vec<[f64; 3]> = (0..MODES)
        .map(|_| {
            let (kx, ky) = (normal(&mut rng) / correlation_m, normal(&mut rng) / correlation_m);
            [kx, ky, std::f64::consts::TAU * rng.random::<f64>()]
        })
        .collect();
    let scale = (2.0 / MODES as f64).sqrt();
    x.par_iter()
        .zip(y.par_iter())
        .with_min_len(256)
        .map(|(&px, &py)| scale * modes.iter().map(|[kx, ky, phase]| (kx * px + ky * py + phase).cos()).sum::<f64>())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Positions on a square grid of `side` × `side` points spaced `step` m.
    fn grid(side: usize, step: f64) -> (Vec<f64>, Vec<f64>) {
        (0..side * side).map(|k| ((k % side) as f64 * step, (k / side) as f64 * step)).unzip()
    }

    #[test]
    fn the_field_has_unit_variance_and_the_stated_correlation() {
        // A 200 mm square at 1 mm, ℓ = 5 mm: some 1,600 correlation areas, so the sample
        // moments sit within a few per cent of the field's (seeds averaged).
        let ell = 5e-3;
        let (x, y) = grid(200, 1e-3);
        let (mut var, mut corr_l, mut corr_3l) = (0.0, 0.0, 0.0);
        let seeds = 4;
        for seed in 0..seeds {
            let g = gaussian_field(&x, &y, ell, seed);
            let n = g.len() as f64;
            let mean = g.iter().sum::<f64>() / n;
            assert!(mean.abs() < 0.1, "seed {seed}: mean {mean}");
            var += g.iter().map(|v| v * v).sum::<f64>() / n;
            // Correlation at lag 5 mm and 15 mm along x.
            let lag = |l: usize| {
                let (mut s, mut c) = (0.0, 0.0);
                for r in 0..200 {
                    for k in 0..200 - l {
                        s += g[r * 200 + k] * g[r * 200 + k + l];
                        c += 1.0;
                    }
                }
                s / c
            };
            corr_l += lag(5);
            corr_3l += lag(15);
        }
        let (var, corr_l, corr_3l) = (var / seeds as f64, corr_l / seeds as f64, corr_3l / seeds as f64);
        println!("variance {var:.3}, correlation at ℓ {corr_l:.3} (exp(−½) = 0.607), at 3ℓ {corr_3l:.3} (0.011)");
        assert!((var - 1.0).abs() < 0.1, "variance {var}");
        assert!((corr_l - (-0.5f64).exp()).abs() < 0.1, "correlation at ℓ: {corr_l}");
        assert!(corr_3l.abs() < 0.08, "correlation at 3ℓ: {corr_3l}");
    }

    #[test]
    fn the_factors_are_a_function_of_position_not_of_the_particles() {
        let s = StrengthScatter { cov: 0.1, correlation_m: 4e-3 };
        // The points of a coarse grid are also points of a fine one: same factor there.
        let (xc, yc) = grid(20, 1e-3);
        let (xf, yf) = grid(40, 0.5e-3);
        let (coarse, fine) = (s.factors(&xc, &yc, 7), s.factors(&xf, &yf, 7));
        for k in 0..xc.len() {
            let (c, r) = (k % 20, k / 20);
            assert_eq!(coarse[k], fine[2 * r * 40 + 2 * c]);
        }
        // Another seed, other flaws; no scatter, no change.
        assert_ne!(coarse, s.factors(&xc, &yc, 8));
        assert!(StrengthScatter::NONE.factors(&xc, &yc, 7).iter().all(|&f| f == 1.0));
        assert!(coarse.iter().all(|&f| f >= MIN_FACTOR));
    }
}
