//! Particle failure (seed §3.3, eqs. 18–19; docs/model.md §7): a particle fails (η = 0) when its maximum
//! principal stress exceeds the tensile strength of its phase (the in-plane one in plane strain,
//! the 3D one in generalised plane strain, §6.1). Aggregates never fail, and
//! failure is irreversible.

use rayon::prelude::*;

use super::geometry::CellGrid;

/// Which particles a candidate's stress ratio is compared with (docs/model.md §7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureScope {
    /// The most critical particle of the whole scene: one crack front moves per round.
    Scene,
    /// The most critical over-stressed particle within this distance (m): fronts farther apart
    /// than it move in the same round.
    Within { radius_m: f64 },
}

/// How many over-stressed particles fail per round.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureOptions {
    /// A round fails every over-stressed particle whose stress ratio σ1/σt is within this
    /// relative band of the largest ratio in its scope: 0 fails only the most critical
    /// particle(s) (sequentially linear, the stress is re-solved after each), 1 fails every
    /// over-stressed particle at once.
    pub band: f64,
    /// Whose largest ratio the band is taken from: the scene's, or the nearby particles'.
    pub scope: FailureScope,
    /// Rounds of fail-and-re-solve allowed within one time step; more is reported as a warning.
    pub max_rounds: usize,
}

/// The particles to fail in this round: intact, breakable (`strength` is `Some`), with
/// σ1 > σt (`principal`: each particle's largest principal stress σ1), and within the band of
/// the most critical in their scope. The particles' positions `x`, `y` (m) are read only for
/// [`FailureScope::Within`].
pub fn select(
    principal: &[f64],
    intact: &[bool],
    strength_pa: &[Option<f64>],
    (x, y): (&[f64], &[f64]),
    options: &FailureOptions,
) -> Vec<usize> {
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
    let keep = |ratio: f64, top: f64| ratio >= (top * (1.0 - options.band)).max(1.0);
    match options.scope {
        FailureScope::Scene => {
            let Some(top) = ratios.iter().map(|r| r.1).reduce(f64::max) else { return Vec::new() };
            ratios.into_iter().filter(|&(_, r)| keep(r, top)).map(|(i, _)| i).collect()
        }
        FailureScope::Within { radius_m } => {
            // Each candidate's top is folded over its neighbours as they are found: no list of
            // them is kept (a radius wider than the scene makes every candidate each one's).
            let points: Vec<[f64; 2]> = ratios.iter().map(|&(i, _)| [x[i], y[i]]).collect();
            let grid = CellGrid::new(&points, radius_m);
            (0..ratios.len())
                .into_par_iter()
                .filter(|&k| keep(ratios[k].1, grid.near(k).map(|q| ratios[q].1).fold(ratios[k].1, f64::max)))
                .map(|k| ratios[k].0)
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selects_within_the_band_and_never_aggregates() {
        let stress = vec![3e6, 2.5e6, 1.5e6, 9e6, 4e6];
        let strength = vec![Some(2e6), Some(2e6), Some(2e6), None, Some(2e6)];
        let intact = vec![true, true, true, true, false];
        let zero = [0.0; 5];
        let position = (&zero[..], &zero[..]);
        let one = FailureOptions { band: 0.0, max_rounds: 10, scope: FailureScope::Scene };
        assert_eq!(select(&stress, &intact, &strength, position, &one), vec![0]);
        let all = FailureOptions { band: 1.0, ..one };
        assert_eq!(select(&stress, &intact, &strength, position, &all), vec![0, 1]);
        let none = vec![1e6; 5];
        assert!(select(&none, &intact, &strength, position, &all).is_empty());
    }

    /// Within a radius, two fronts farther apart than it fail in the same round, each only
    /// its own most critical particle; a front's weaker neighbour within the radius waits, and
    /// the whole scene as scope is the global band again.
    #[test]
    fn a_radius_lets_distant_fronts_fail_in_one_round() {
        // Two clusters 20 mm apart; in each the leader and a weaker particle 1 mm from it.
        // Cells of the 5 mm radius straddle x = 0, so the neighbours' cells are searched too.
        let x = [-0.5e-3, 0.5e-3, 20e-3, 21e-3, 26.5e-3];
        let position = (&x[..], &[0.0; 5][..]);
        let stress = vec![3.0e6, 2.2e6, 2.4e6, 2.6e6, 2.05e6];
        let strength = vec![Some(2e6); 5];
        let intact = vec![true; 5];
        let band = 0.05;
        let scene = FailureOptions { band, max_rounds: 10, scope: FailureScope::Scene };
        assert_eq!(select(&stress, &intact, &strength, position, &scene), vec![0]);
        let within = FailureOptions { scope: FailureScope::Within { radius_m: 5e-3 }, ..scene };
        // 0 leads its cluster, 3 leads the other, 4 is 5.5 mm from 3 and leads its own scope.
        assert_eq!(select(&stress, &intact, &strength, position, &within), vec![0, 3, 4]);
        // A radius wider than the scene is the scene.
        let wide = FailureOptions { scope: FailureScope::Within { radius_m: 1.0 }, ..scene };
        assert_eq!(select(&stress, &intact, &strength, position, &wide), vec![0]);
        // With 6 mm the last particle is in the second front's scope and waits.
        let six = FailureOptions { scope: FailureScope::Within { radius_m: 6e-3 }, ..scene };
        assert_eq!(select(&stress, &intact, &strength, position, &six), vec![0, 3]);
    }
}
