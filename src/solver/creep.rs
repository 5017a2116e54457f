//! Creep of the cement phases (docs/model.md §5.3): the basic creep of fib Model Code 2010, as an
//! age-adjusted effective modulus (Trost 1967; Bažant 1972) or as an ageing Kelvin chain solved
//! by the exponential algorithm (Bažant & Wu 1974; Jirásek & Bažant 2002, ch. 28). Aggregates do
//! not creep.
//!
//! Compliances here are dimensionless: times E₂₈ of the particle's phase (J·E₂₈), so that one
//! chain serves every cement phase with its own stiffness.

use serde::{Deserialize, Serialize};

use super::ageing::SECONDS_PER_DAY;

/// Which creep law (`creep.model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CreepModel {
    /// E'' = E(t₀) / (1 + χ φ(t, t₀)) on the whole stress: one modulus, no history.
    EffectiveModulus,
    /// An ageing Kelvin chain fitted to φ(t, t₀): each step an incremental modulus and the
    /// chain's history as an eigenstrain.
    KelvinChain,
}

/// fib Model Code 2010's basic creep coefficient (eqs. 5.1-64 to 5.1-66, normal cement at 20 °C,
/// so t₀,adj = t₀): φ_bc(t, t₀) = 1.8 / f_cm^0.7 · ln((30/t₀ + 0.035)² (t − t₀) + 1), ages in days.
/// Drying creep (φ_dc, a cross-section average the code fits to members) is left out: the
/// meso-model resolves the moisture it would stand for (docs/model.md §5.3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasicCreep {
    /// Mean compressive strength f_cm (MPa; `creep.fcm_mpa`).
    pub fcm_mpa: f64,
}

impl BasicCreep {
    /// φ_bc(t, t₀), 0 before loading.
    pub fn coefficient(&self, age_days: f64, loading_age_days: f64) -> f64 {
        if age_days <= loading_age_days {
            return 0.0;
        }
        self.amplitude() * (self.rate(loading_age_days) * (age_days - loading_age_days)).ln_1p()
    }

    /// 1.8 / f_cm^0.7.
    fn amplitude(&self) -> f64 {
        1.8 / self.fcm_mpa.powf(0.7)
    }

    /// (30/t₀ + 0.035)² (1/day): the younger the concrete, the sooner it creeps.
    fn rate(&self, loading_age_days: f64) -> f64 {
        (30.0 / loading_age_days + 0.035).powi(2)
    }
}

/// The load duration (days) at which the chain's ageing follows the code (see
/// [`KelvinChain::ageing`]): the seed's 28 days of drying.
const AGEING_DURATION_DAYS: f64 = 28.0;

/// Load durations the chain is fitted at, log-spaced from well below the first retardation
/// time to the horizon.
const FIT_SAMPLES: usize = 80;

/// The longest load duration the chain is fitted to (days): beyond the seed's 28 days; much
/// longer (1,000 days), ageing units of positive compliance cannot follow the code's logarithmic
/// creep (measured: the fit is off by more than `MAX_FIT_ERROR`). A run beyond it is warned.
pub const FIT_HORIZON_DAYS: f64 = 100.0;

/// Why a chain cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CreepError {
    #[error("creep.retardation_times_days: {0}")]
    RetardationTimes(String),
}

/// An ageing Kelvin chain: units μ with retardation times τ_μ and compliances c_μ(t) that age
/// with the concrete, J(t, t') = 1/E(t') + Σ_μ ∫_{t'}^{t} c_μ(s) e^{−(t−s)/τ_μ} / τ_μ ds for a
/// stress held from t' (each unit's strain obeys γ̇ + γ/τ = c(t) σ/τ).
#[derive(Clone, Debug, PartialEq)]
pub struct KelvinChain {
    /// τ_μ (days).
    pub retardation_days: Vec<f64>,
    /// c_μ·E₂₈ for a load applied at `loading_age_days`.
    pub compliance: Vec<f64>,
    /// The age the compliances were fitted at: the start of drying (days).
    pub loading_age_days: f64,
    basic: BasicCreep,
}

/// The coefficients of one step of the exponential algorithm (docs/model.md §5.3).
#[derive(Clone, Debug, PartialEq)]
pub struct ChainStep {
    /// β_μ = e^{−Δt/τ_μ}.
    pub decay: Vec<f64>,
    /// (1 − λ_μ) c_μ(t_mid) with λ_μ = (1 − β_μ) τ_μ / Δt: the share of the step's stress
    /// increment each unit takes at once.
    pub instant: Vec<f64>,
    /// c_μ(t_mid).
    pub compliance: Vec<f64>,
}

impl KelvinChain {
    /// Fits the chain's compliances by non-negative least squares to φ_bc(t₀ + ξ, t₀) over load
    /// durations ξ from a tenth of the first retardation time to [`FIT_HORIZON_DAYS`], the units
    /// ageing as they will in the run (so that a load at the start of drying creeps as the code
    /// says). Retardation times that cannot fit it within 5 % with compliances ≥ 0 are refused.
    pub fn fit(basic: BasicCreep, loading_age_days: f64, retardation_days: &[f64]) -> Result<Self, CreepError> {
        if retardation_days.is_empty() {
            return Err(CreepError::RetardationTimes("empty (allowed: one to twelve times > 0, increasing)".into()));
        }
        if retardation_days.iter().any(|&t| !(t > 0.0 && t.is_finite()))
            || retardation_days.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(CreepError::RetardationTimes(format!(
                "{retardation_days:?} (allowed: times > 0 days, strictly increasing)"
            )));
        }
        let m = retardation_days.len();
        let (lo, hi) = (0.1 * retardation_days[0], FIT_HORIZON_DAYS.min(10.0 * retardation_days[m - 1]));
        let mut normal = vec![0.0; m * m];
        let mut rhs = vec![0.0; m];
        let ageing = |t: f64| ageing_of(&basic, loading_age_days, t);
        for k in 0..FIT_SAMPLES {
            let xi = lo * (hi / lo).powf(k as f64 / (FIT_SAMPLES - 1) as f64);
            let target = basic.coefficient(loading_age_days + xi, loading_age_days);
            let (t, t_load) = (loading_age_days + xi, loading_age_days);
            let row: Vec<f64> = retardation_days.iter().map(|&tau| unit_creep(&ageing, tau, t, t_load)).collect();
            for a in 0..m {
                rhs[a] += row[a] * target;
                for b in 0..m {
                    normal[a * m + b] += row[a] * row[b];
                }
            }
        }
        // Non-negative least squares: a unit of negative compliance would make J decrease.
        let compliance = non_negative_least_squares(&normal, &rhs, m);
        let chain = KelvinChain { retardation_days: retardation_days.to_vec(), compliance, loading_age_days, basic };
        // The fit must follow the code over the durations it was fitted to.
        let scale = basic.coefficient(loading_age_days + hi, loading_age_days);
        let worst = (0..FIT_SAMPLES)
            .map(|k| {
                let xi = lo * (hi / lo).powf(k as f64 / (FIT_SAMPLES - 1) as f64);
                let t = loading_age_days + xi;
                (chain.creep_compliance(t, loading_age_days) - basic.coefficient(t, loading_age_days)).abs()
            })
            .fold(0.0, f64::max)
            / scale;
        if worst.is_nan() || worst > MAX_FIT_ERROR {
            return Err(CreepError::RetardationTimes(format!(
                "{retardation_days:?} fit Model Code 2010's creep with positive compliances only {:.0} % off it (allowed: times that fit it within {:.0} %, e.g. one per decade from 0.01 to 1000 days)",
                100.0 * worst,
                100.0 * MAX_FIT_ERROR
            )));
        }
        Ok(chain)
    }

    /// How the unit compliances age: c_μ(t) = c_μ(t₀) · g(t) with g(t) = φ_bc(t + 28, t) / φ_bc(t₀ + 28, t₀),
    /// so that a load held 28 days creeps as the code says whenever it is applied (in between,
    /// the chain's own law).
    pub fn ageing(&self, age_days: f64) -> f64 {
        ageing_of(&self.basic, self.loading_age_days, age_days)
    }

    /// The coefficients of a step from `age_days` to `age_days + dt_days`.
    pub fn step(&self, age_days: f64, dt_days: f64) -> ChainStep {
        let g = self.ageing(age_days + 0.5 * dt_days);
        let mut s = ChainStep { decay: Vec::new(), instant: Vec::new(), compliance: Vec::new() };
        for (&tau, &c) in self.retardation_days.iter().zip(&self.compliance) {
            let x = dt_days / tau;
            let decay = (-x).exp();
            // 1 − λ = 1 − (1 − β)/x, written to keep its digits for small x.
            let one_minus_lambda = if x < 1e-6 { 0.5 * x } else { 1.0 - (-(-x).exp_m1()) / x };
            s.decay.push(decay);
            s.instant.push(one_minus_lambda * c * g);
            s.compliance.push(c * g);
        }
        s
    }

    /// The chain's creep compliance (J − 1/E)·E₂₈ at `age_days` for a stress held from
    /// `loading_age_days`, by quadrature of its definition (the tests' reference).
    pub fn creep_compliance(&self, age_days: f64, loading_age_days: f64) -> f64 {
        let ageing = |t: f64| self.ageing(t);
        self.retardation_days
            .iter()
            .zip(&self.compliance)
            .map(|(&tau, &c)| c * unit_creep(&ageing, tau, age_days, loading_age_days))
            .sum()
    }
}

/// g(t) = φ_bc(t + 28, t) / φ_bc(t₀ + 28, t₀): see [`KelvinChain::ageing`].
fn ageing_of(basic: &BasicCreep, loading_age_days: f64, age_days: f64) -> f64 {
    let at = |t: f64| basic.coefficient(t + AGEING_DURATION_DAYS, t);
    at(age_days) / at(loading_age_days)
}

/// The strain at age t of a unit of retardation time τ and compliance g(s) (unit at the loading
/// age) under a unit stress held from t': ∫_{t'}^{t} g(s) e^{−(t−s)/τ}/τ ds, by Simpson's rule on
/// a grid graded towards s = t, where the kernel lives.
fn unit_creep(ageing: &impl Fn(f64) -> f64, tau: f64, age_days: f64, loading_age_days: f64) -> f64 {
    let duration = age_days - loading_age_days;
    if duration <= 0.0 {
        return 0.0;
    }
    const INTERVALS: usize = 400;
    // Substitution s = t − duration·q², q ∈ [0, 1]: ds = 2 duration q dq.
    let f = |q: f64| {
        let s = age_days - duration * q * q;
        ageing(s) * (-(age_days - s) / tau).exp() / tau * 2.0 * duration * q
    };
    let mut sum = 0.0;
    for k in 0..INTERVALS {
        let (a, b) = (k as f64 / INTERVALS as f64, (k + 1) as f64 / INTERVALS as f64);
        sum += (b - a) / 6.0 * (f(a) + 4.0 * f(0.5 * (a + b)) + f(b));
    }
    sum
}

/// The age-adjusted effective modulus over E(t₀): 1 / (1 + χ φ(t, t₀)).
pub fn effective_modulus_factor(
    basic: &BasicCreep,
    aging_coefficient: f64,
    age_days: f64,
    loading_age_days: f64,
) -> f64 {
    1.0 / (1.0 + aging_coefficient * basic.coefficient(age_days, loading_age_days))
}

/// A scene's creep.
#[derive(Clone, Debug, PartialEq)]
pub struct Creep {
    pub model: CreepModel,
    pub basic: BasicCreep,
    /// χ of the effective modulus (`creep.aging_coefficient`).
    pub aging_coefficient: f64,
    /// The chain, for `kelvin_chain`.
    pub chain: Option<KelvinChain>,
}

/// Days in `seconds`.
pub fn days(seconds: f64) -> f64 {
    seconds / SECONDS_PER_DAY
}

/// The largest departure of a fitted chain from the code's creep coefficient over the fitted
/// durations, relative to the coefficient at the horizon.
const MAX_FIT_ERROR: f64 = 0.05;

/// min ½ xᵀ Q x − cᵀ x over x ≥ 0 (Q symmetric positive definite, row-major n×n) by the
/// active-set method of Lawson & Hanson (1974), on the normal equations.
fn non_negative_least_squares(q: &[f64], c: &[f64], n: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let scale = c.iter().map(|v| v.abs()).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    for _ in 0..3 * n {
        let gradient: Vec<f64> = (0..n).map(|i| c[i] - (0..n).map(|j| q[i * n + j] * x[j]).sum::<f64>()).collect();
        let Some(enter) = (0..n)
            .filter(|&j| !passive[j] && gradient[j] > 1e-12 * scale)
            .max_by(|&a, &b| gradient[a].total_cmp(&gradient[b]))
        else {
            break;
        };
        passive[enter] = true;
        loop {
            let set: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
            let k = set.len();
            let sub: Vec<f64> = set.iter().flat_map(|&a| set.iter().map(move |&b| q[a * n + b])).collect();
            let rhs: Vec<f64> = set.iter().map(|&a| c[a]).collect();
            let Some(z) = solve_dense(sub, rhs, k) else { return x };
            if z.iter().all(|&v| v > 0.0) {
                for (&j, &v) in set.iter().zip(&z) {
                    x[j] = v;
                }
                break;
            }
            // Step towards z until the first passive variable reaches zero, and drop it.
            let alpha = set
                .iter()
                .zip(&z)
                .filter(|(_, &v)| v <= 0.0)
                .map(|(&j, &v)| x[j] / (x[j] - v))
                .fold(f64::INFINITY, f64::min);
            for (&j, &v) in set.iter().zip(&z) {
                x[j] += alpha * (v - x[j]);
                if x[j] <= 1e-15 * scale {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
        }
    }
    x
}

/// x with A x = b (row-major n×n A) by Gaussian elimination with partial pivoting; `None` when
/// A is singular to rounding.
fn solve_dense(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    let scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))?;
        if a[pivot * n + col].abs().is_nan() || a[pivot * n + col].abs() <= 1e-14 * scale {
            return None;
        }
        for k in 0..n {
            a.swap(col * n + k, pivot * n + k);
        }
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row * n + col] / a[col * n + col];
            for k in col..n {
                a[row * n + k] -= f * a[col * n + k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let tail: f64 = (row + 1..n).map(|k| a[row * n + k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row * n + row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DECADES: [f64; 6] = [0.01, 0.1, 1.0, 10.0, 100.0, 1000.0];

    #[test]
    fn the_code_creep_coefficient_has_its_closed_form() {
        let b = BasicCreep { fcm_mpa: 38.0 };
        let expect = 1.8 / 38f64.powf(0.7) * ((30.0f64 / 7.0 + 0.035).powi(2) * 21.0 + 1.0).ln();
        assert!((b.coefficient(28.0, 7.0) - expect).abs() < 1e-12);
        assert_eq!(b.coefficient(7.0, 7.0), 0.0);
        assert!((effective_modulus_factor(&b, 0.8, 28.0, 7.0) - 1.0 / (1.0 + 0.8 * expect)).abs() < 1e-15);
    }

    /// The decade chain follows the code's φ_bc for a load at the start of drying within 3 % of
    /// φ_bc(t₀ + 28, t₀) over 28 days (measured: below 1.5 %); its own compliance at t₀ is
    /// the code's by construction of the ageing.
    #[test]
    fn the_decade_chain_fits_the_code() {
        let b = BasicCreep { fcm_mpa: 38.0 };
        let chain = KelvinChain::fit(b, 7.0, &DECADES).unwrap();
        let scale = b.coefficient(35.0, 7.0);
        let mut worst = 0.0f64;
        for k in 0..=56 {
            let xi = 28.0 * (k as f64 / 56.0).powi(3);
            let sum = chain.creep_compliance(7.0 + xi, 7.0);
            worst = worst.max((sum - b.coefficient(7.0 + xi, 7.0)).abs() / scale);
        }
        println!("chain {:?}: worst fit error {:.3} % of φ(35, 7)", chain.compliance, 100.0 * worst);
        assert!(worst < 0.03, "{worst}");
        assert!((chain.ageing(7.0) - 1.0).abs() < 1e-15 && chain.ageing(28.0) < 1.0);
    }

    #[test]
    fn retardation_times_that_cannot_fit_are_refused_naming_the_key() {
        let b = BasicCreep { fcm_mpa: 38.0 };
        for bad in [vec![], vec![1.0, 1.0], vec![-1.0, 10.0], vec![0.001, 0.0011, 0.0012, 1000.0]] {
            let e = KelvinChain::fit(b, 7.0, &bad).unwrap_err().to_string();
            assert!(e.starts_with("creep.retardation_times_days"), "{bad:?}: {e}");
        }
    }

    #[test]
    fn a_step_of_the_chain_has_the_exponential_algorithms_coefficients() {
        let b = BasicCreep { fcm_mpa: 38.0 };
        let chain = KelvinChain::fit(b, 7.0, &DECADES).unwrap();
        let s = chain.step(7.0, 1.0);
        let g = chain.ageing(7.5);
        for k in 0..DECADES.len() {
            let x: f64 = 1.0 / DECADES[k];
            let lambda = (1.0 - (-x).exp()) / x;
            assert!((s.decay[k] - (-x).exp()).abs() < 1e-15);
            assert!((s.instant[k] - (1.0 - lambda) * chain.compliance[k] * g).abs() < 1e-12 * chain.compliance[k]);
        }
    }
}
