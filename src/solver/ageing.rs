//! Ageing of the cement phases: stiffness and tensile strength grow with the concrete's age
//! (fib Model Code 2010 §5.1.9; docs/model.md §5.2). Aggregates do not age.

/// Seconds in a day: ages are in days, as the code writes them.
pub const SECONDS_PER_DAY: f64 = 86_400.0;

/// The age (days) at which the code's strength and stiffness are the reference ones.
const REFERENCE_AGE_DAYS: f64 = 28.0;

/// Exponent of β_cc in the tensile strength's development from 28 days on (Eurocode 2
/// §3.1.2(9): α = 1 before 28 days, 2/3 after).
const LATE_STRENGTH_EXPONENT: f64 = 2.0 / 3.0;

/// The concrete's age and the code's development functions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ageing {
    /// Age of the concrete when drying starts (days; `drying.start_age_days`).
    pub start_age_days: f64,
    /// The cement's strength-development coefficient s of β_cc (MC2010 Table 5.1-9: 0.20 rapid,
    /// 0.25 normal, 0.38 slow hardening; `ageing.cement_s`).
    pub cement_s: f64,
}

impl Ageing {
    /// The age (days) after `time_s` of drying.
    pub fn age_days(&self, time_s: f64) -> f64 {
        self.start_age_days + time_s / SECONDS_PER_DAY
    }

    /// β_cc(t) = exp(s (1 − √(28/t))) (MC2010 eq. 5.1-51): the compressive strength over its
    /// 28-day value.
    pub fn beta_cc(&self, age_days: f64) -> f64 {
        (self.cement_s * (1.0 - (REFERENCE_AGE_DAYS / age_days).sqrt())).exp()
    }

    /// E(t)/E₂₈ = β_cc(t)^0.5 (MC2010 eq. 5.1-56).
    pub fn youngs_factor(&self, age_days: f64) -> f64 {
        self.beta_cc(age_days).sqrt()
    }

    /// f_ct(t)/f_ct,28 = β_cc(t) before 28 days and β_cc(t)^(2/3) after (Eurocode 2 §3.1.2(9);
    /// MC2010 gives no separate law for tension).
    pub fn strength_factor(&self, age_days: f64) -> f64 {
        let b = self.beta_cc(age_days);
        if age_days < REFERENCE_AGE_DAYS {
            b
        } else {
            b.powf(LATE_STRENGTH_EXPONENT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_development_functions_meet_their_28_day_values() {
        let a = Ageing { start_age_days: 3.0, cement_s: 0.25 };
        assert!((a.beta_cc(28.0) - 1.0).abs() < 1e-15);
        assert!((a.youngs_factor(28.0) - 1.0).abs() < 1e-15 && (a.strength_factor(28.0) - 1.0).abs() < 1e-15);
        // At 7 days: exp(0.25 (1 − 2)) = 0.7788; E 0.8825.
        assert!((a.beta_cc(7.0) - (-0.25f64).exp()).abs() < 1e-12);
        assert!((a.youngs_factor(7.0) - (-0.125f64).exp()).abs() < 1e-12);
        // Growing, and above 1 after 28 days, towards exp(s).
        let mut last = 0.0;
        for t in [1.0, 3.0, 7.0, 28.0, 90.0, 365.0] {
            let f = a.strength_factor(t);
            assert!(f > last && f < 0.25f64.exp());
            last = f;
        }
        assert!((a.age_days(2.0 * SECONDS_PER_DAY) - 5.0).abs() < 1e-12);
    }
}
