//! The few statistics the report needs (docs/model.md §16): the mean of a scheme's runs with a
//! Student-t interval, the difference of two schemes' means (Welch), and the least-squares
//! slope of a metric against the value a family varies, each at 95 % confidence.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Two-sided confidence of every interval the report gives.
pub const CONFIDENCE: f64 = 0.95;

/// The two-sided `CONFIDENCE` quantile of Student's t with `df` degrees of freedom.
pub fn t_quantile(df: f64) -> f64 {
    let t = StudentsT::new(0.0, 1.0, df).expect("df > 0 is checked by the callers");
    t.inverse_cdf(0.5 + CONFIDENCE / 2.0)
}

/// A mean with its spread and the `CONFIDENCE` interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one value.
    pub sd: f64,
    /// The interval's ends; `None` with fewer than two values.
    pub bounds: Option<(f64, f64)>,
}

impl Interval {
    /// Whether the whole interval lies above (`Some(true)`) or below (`Some(false)`) zero;
    /// `None` if it holds zero or there is none.
    pub fn sign(&self) -> Option<bool> {
        let (lo, hi) = self.bounds?;
        if lo > 0.0 {
            Some(true)
        } else if hi < 0.0 {
            Some(false)
        } else {
            None
        }
    }
}

/// The mean of `values` with its t interval (`None` when empty).
pub fn mean_interval(values: &[f64]) -> Option<Interval> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some(Interval { n, mean, sd: 0.0, bounds: None });
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let sd = var.sqrt();
    let half = t_quantile((n - 1) as f64) * sd / (n as f64).sqrt();
    Some(Interval { n, mean, sd, bounds: Some((mean - half, mean + half)) })
}

/// mean(a) − mean(b) with Welch's interval (unequal variances, Welch–Satterthwaite degrees
/// of freedom). `None` unless both have two values or more.
pub fn difference_interval(a: &[f64], b: &[f64]) -> Option<Interval> {
    let (ia, ib) = (mean_interval(a)?, mean_interval(b)?);
    if ia.n < 2 || ib.n < 2 {
        return None;
    }
    let (va, vb) = (ia.sd * ia.sd / ia.n as f64, ib.sd * ib.sd / ib.n as f64);
    let mean = ia.mean - ib.mean;
    let se = (va + vb).sqrt();
    if se == 0.0 {
        // Both without spread: the difference is exact.
        return Some(Interval { n: ia.n + ib.n, mean, sd: 0.0, bounds: Some((mean, mean)) });
    }
    let df = (va + vb).powi(2) / (va * va / (ia.n - 1) as f64 + vb * vb / (ib.n - 1) as f64);
    let half = t_quantile(df) * se;
    Some(Interval { n: ia.n + ib.n, mean, sd: se, bounds: Some((mean - half, mean + half)) })
}

/// The least-squares slope of y on x, given as the fitted change over the span of x
/// (slope × (x_max − x_min)), with its t interval on n − 2 degrees of freedom. `None` with
/// fewer than three points or a single x.
pub fn change_interval(x: &[f64], y: &[f64]) -> Option<Interval> {
    let n = x.len();
    if n < 3 || y.len() != n {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n as f64, y.iter().sum::<f64>() / n as f64);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let residual: f64 = x.iter().zip(y).map(|(a, b)| (b - my - slope * (a - mx)).powi(2)).sum();
    let se = (residual / (n - 2) as f64 / sxx).sqrt();
    let span = x.iter().copied().fold(f64::NEG_INFINITY, f64::max) - x.iter().copied().fold(f64::INFINITY, f64::min);
    let (change, half) = (slope * span, t_quantile((n - 2) as f64) * se * span);
    Some(Interval { n, mean: change, sd: se * span, bounds: Some((change - half, change + half)) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Two-sided 95 % points of Student's t (any statistics table).
        for (df, t) in [(1.0, 12.706), (2.0, 4.303), (4.0, 2.776), (9.0, 2.262), (30.0, 2.042)] {
            assert!((t_quantile(df) - t).abs() < 1e-3, "df {df}: {} against {t}", t_quantile(df));
        }
    }

    #[test]
    fn a_mean_interval_is_centred_and_as_wide_as_the_t_rule_says() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        let i = mean_interval(&v).unwrap();
        assert_eq!(i.mean, 3.0);
        assert!((i.sd - 2.5f64.sqrt()).abs() < 1e-12);
        let (lo, hi) = i.bounds.unwrap();
        assert!((hi - 3.0 - 2.776 * 2.5f64.sqrt() / 5f64.sqrt()).abs() < 1e-3);
        assert!((3.0 - lo - (hi - 3.0)).abs() < 1e-12);
        assert!(mean_interval(&[7.0]).unwrap().bounds.is_none());
    }

    #[test]
    fn an_exact_line_has_its_change_and_a_zero_width_interval() {
        let x = [0.1, 0.2, 0.3, 0.4];
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 5.0 * v).collect();
        let c = change_interval(&x, &y).unwrap();
        assert!((c.mean + 1.5).abs() < 1e-12, "{c:?}");
        assert_eq!(c.sign(), Some(false));
        // Noise with no trend: the interval holds zero.
        let y = [1.0, 3.0, 1.0, 3.0, 1.0, 3.0];
        let x = [1.0, 1.0, 2.0, 2.0, 3.0, 3.0];
        assert_eq!(change_interval(&x, &y).unwrap().sign(), None);
    }

    #[test]
    fn welch_separates_distinct_groups_and_not_overlapping_ones() {
        let d = difference_interval(&[10.0, 11.0, 10.5], &[1.0, 1.5, 0.5]).unwrap();
        assert_eq!(d.sign(), Some(true));
        assert!((d.mean - 9.5).abs() < 1e-12);
        let d = difference_interval(&[1.0, 3.0, 2.0], &[1.5, 2.5, 2.0]).unwrap();
        assert_eq!(d.sign(), None);
    }
}
