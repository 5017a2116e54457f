//! Particle failure (seed §3.3, eqs. 18–19; docs/model.md §7): a particle fails (η = 0) when its maximum
//! principal stress exceeds the tensile strength of its phase (the in-plane one in plane strain,
//! the 3D one in generalised plane strain, §6.1). Aggregates never fail, and
//! failure is irreversible.

use rayon::prelude::*;

/// How many over-stressed particles fail per round.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureOptions {
    /// A round fails every over-stressed particle whose stress ratio σ1/σt is within this
    /// relative band of the round's largest ratio: 0 fails only the most critical particle(s)
    /// (sequentially linear, the stress is re-solved after each), 1 fails every over-stressed
    /// particle at once.
    pub band: f64,
    /// Rounds of fail-and-re-solve allowed within one time step; more is reported as a warning.
    pub max_rounds: usize,
}

/// The particles to fail in this round: intact, breakable (`strength` is `Some`), with
/// σ1 > σt (`principal`: each particle's largest principal stress σ1), and within the band of
/// the most critical.
pub fn select(principal: &[f64], intact: &[bool], strength_pa: &[Option<f64>], options: &FailureOptions) -> Vec<usize> {
    let ratios: Vec<(usize, f64)> = (0..principal.len())
        .into_par_iter()
        .filter_map(|i| {
            let st = strength_pa[i]?;
            if !intact[i] {
                return None;
            }
            let ratio = principal[i] / st;
            (ratio > 1.0).then_some((i, ratio))
        })
        .collect();
    let Some(top) = ratios.iter().map(|r| r.1).reduce(f64::max) else { return Vec::new() };
    let threshold = (top * (1.0 - options.band)).max(1.0);
    ratios.into_iter().filter(|&(_, r)| r >= threshold).map(|(i, _)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selects_within_the_band_and_never_aggregates() {
        let stress = vec![3e6, 2.5e6, 1.5e6, 9e6, 4e6];
        let strength = vec![Some(2e6), Some(2e6), Some(2e6), None, Some(2e6)];
        let intact = vec![true, true, true, true, false];
        let one = FailureOptions { band: 0.0, max_rounds: 10 };
        assert_eq!(select(&stress, &intact, &strength, &one), vec![0]);
        let all = FailureOptions { band: 1.0, max_rounds: 10 };
        assert_eq!(select(&stress, &intact, &strength, &all), vec![0, 1]);
        let none = vec![1e6; 5];
        assert!(select(&none, &intact, &strength, &all).is_empty());
    }
}
