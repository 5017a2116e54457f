//! Fracture laws (docs/model.md §7): how a particle loses stiffness once it reaches its strength.
//!
//! Both laws are saw-tooth laws of sequentially linear analysis (Rots & Invernizzi 2004): a
//! particle is linear elastic with a secant stiffness factor s_k (k = 0 … N, s_0 = 1, s_N = 0)
//! until its maximum principal stress reaches the tooth's strength f_k; then it drops to the
//! next tooth and the equilibrium is found again. The quasi-static system stays symmetric
//! positive definite at every step.
//!
//! - [`CrackModel::Strength`], the seed's model: one tooth, so a particle that reaches σt
//!   carries nothing after. It dissipates σt²/(2E) per unit volume, which tends to zero with
//!   the particle size.
//! - [`CrackModel::CrackBand`] (Bažant & Oh 1983): the teeth follow a softening envelope
//!   ([`Softening`]: linear by default, or exponential) whose area, in the band of one
//!   particle (width h = dx), is G_f / h, so a particle cracked through dissipates G_f·dx per
//!   unit thickness whatever dx is: a crack of length L costs G_f·L.

use serde::{Deserialize, Serialize};

/// The teeth of the crack band sit at the shares (k/N)^3 of the softening branch: a power so
/// that the first teeth resolve the first micrometres of opening (docs/model.md §7.1).
const TOOTH_SPACING_POWER: i32 = 3;

/// `max_drop` of a saw-tooth whose teeth are the N of the cubic spacing only (the default).
pub const NO_DROP_CAP: f64 = 1.0;

/// Bisections that place a tooth between two of the cubic spacing (to 2⁻⁶⁰ of the branch).
const SHARE_BISECTIONS: usize = 60;

/// Which fracture law the cracking effect uses (docs/model.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrackModel {
    /// The seed's: a particle fails at its strength and carries nothing after.
    Strength,
    /// Crack band with a softening envelope ([`Softening`]) and a fracture energy per phase.
    CrackBand,
}

/// The crack band's softening envelope σ = f_t g(x) over the share x ∈ [0, 1] of its branch
/// from ε_0 to ε_u (docs/model.md §7.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Softening {
    /// g = 1 − x.
    #[default]
    Linear,
    /// g = (e^(−c x) − e^(−c)) / (1 − e^(−c)) with c = [`EXPONENTIAL_DECAY`]: the exponential
    /// law's steep start (Hordijk's and fib MC2010's laws drop to a quarter of f_t within a
    /// fifth of their opening), ended at the branch's end so that the last tooth carries
    /// nothing.
    Exponential,
}

/// The exponential envelope's decay over its branch: at x = 0.2 it carries 37 % of f_t.
pub const EXPONENTIAL_DECAY: f64 = 5.0;

impl Softening {
    /// g(x), the strength left at the share x of the branch.
    pub fn strength_share(self, x: f64) -> f64 {
        match self {
            Softening::Linear => 1.0 - x,
            Softening::Exponential => {
                let end = (-EXPONENTIAL_DECAY).exp();
                ((-EXPONENTIAL_DECAY * x).exp() - end) / (1.0 - end)
            }
        }
    }

    /// −g′(0), the envelope's initial slope over the linear one's.
    fn initial_slope(self) -> f64 {
        match self {
            Softening::Linear => 1.0,
            Softening::Exponential => EXPONENTIAL_DECAY / (1.0 - (-EXPONENTIAL_DECAY).exp()),
        }
    }

    /// ∫₀¹ g(x) dx, the envelope's area over f_t (ε_u − ε_0).
    fn area(self) -> f64 {
        match self {
            Softening::Linear => 0.5,
            Softening::Exponential => {
                let end = (-EXPONENTIAL_DECAY).exp();
                ((1.0 - end) / EXPONENTIAL_DECAY - end) / (1.0 - end)
            }
        }
    }
}

/// The share of the softening branch in [`lo`, `hi`] where `secant`, decreasing in it, falls to
/// `level` (bisected to 2⁻⁶⁰ of the interval).
fn share_at_secant(secant: impl Fn(f64) -> f64, lo: f64, hi: f64, level: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..SHARE_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if secant(mid) > level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The saw-tooth of one phase at one particle size.
#[derive(Clone, Debug, PartialEq)]
pub struct SawTooth {
    /// Secant stiffness factor of each tooth, s_0 = 1 … s_N = 0.
    pub stiffness: Vec<f64>,
    /// Strength (Pa, maximum principal stress) of teeth 0 … N − 1.
    pub strength_pa: Vec<f64>,
    /// The envelope's final strain ε_u (0 for the strength law).
    pub final_strain: f64,
}

/// Why a softening law cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SawToothError {
    /// The band is wider than 2 E G_f / f_t²: the softening branch would snap back.
    #[error(
        "the crack band ({band_mm} mm: one particle, or the widest cell of cracks.band_cell_mm) is wider than \
         2·E·G_f/f_t² = {limit_mm:.4} mm, so the softening law would snap back (allowed: G_f > f_t²·h/(2E) = \
         {min_gf_n_per_m:.4} N/m, or a narrower band: a finer dx, smaller cells)"
    )]
    SnapBack { band_mm: f64, limit_mm: f64, min_gf_n_per_m: f64 },
}

impl SawTooth {
    /// The seed's law: one tooth at strength `strength_pa`, then nothing.
    pub fn strength(strength_pa: f64) -> Self {
        SawTooth { stiffness: vec![1.0, 0.0], strength_pa: vec![strength_pa], final_strain: 0.0 }
    }

    /// Linear softening σ = f_t (ε_u − ε)/(ε_u − ε_0) from ε_0 = f_t/E, cut into `teeth` teeth
    /// whose peaks lie on the envelope at the shares x_k = (k/N)³ of the softening branch,
    /// ε_k = ε_0 + x_k (ε_u − ε_0). The spacing depends on k/N only, so the teeth sit at the same
    /// crack openings whatever dx is, and closely near the peak: in a particle ε_u/ε_0 is in
    /// the hundreds, and equal strength steps f_t (1 − k/N) (Rots et al.) would drop 99 % of the
    /// stiffness at the first tooth, which behaves like the strength law until the crack is
    /// tens of µm open (docs/model.md §7.1). The envelope's end ε_u is
    /// set so that the dissipation of the teeth themselves, Σ_k ½ (s_k − s_{k+1}) E ε_k², equals
    /// G_f / h: the energy is exact for the saw-tooth that runs, not only for many teeth.
    pub fn linear_softening(
        youngs_pa: f64,
        strength_pa: f64,
        gf_n_per_m: f64,
        band_m: f64,
        teeth: usize,
    ) -> Result<Self, SawToothError> {
        Self::softening(Softening::Linear, youngs_pa, strength_pa, gf_n_per_m, band_m, teeth, NO_DROP_CAP)
    }

    /// As [`Self::linear_softening`] on the envelope `law` (docs/model.md §7.1). The band must
    /// not snap back: with the opening w = h (ε − σ/E), the band's strain grows as its stress
    /// falls while h < E / max|dσ/dw|, and the steepest |dσ/dw| is f_t |g′(0)| / w_u with
    /// w_u = G_f / (f_t ∫g), so h < E G_f / (f_t² ∫g |g′(0)|): the linear law's 2 E G_f / f_t²
    /// (∫g = ½, |g′(0)| = 1) over 2 ∫g |g′(0)| (1.95 for the exponential envelope).
    ///
    /// `max_drop` (≤ 1) caps the share of its stress a particle loses in one drop before the
    /// last, s_{k+1}/s_k ≥ 1 − max_drop: where two of the N teeth are further apart, teeth are
    /// put between them on the envelope at that ratio (docs/model.md §7.10). The cubic spacing
    /// keeps the openings of the teeth the same at every dx but not their drops: the first drop
    /// keeps ε_0/ε_1 of the stress, and ε_1 − ε_0 = x_1 (ε_u − ε_0) grows as 1/dx.
    pub fn softening(
        law: Softening,
        youngs_pa: f64,
        strength_pa: f64,
        gf_n_per_m: f64,
        band_m: f64,
        teeth: usize,
        max_drop: f64,
    ) -> Result<Self, SawToothError> {
        // One tooth drops straight to zero at f_t and dissipates ½ f_t ε_0 whatever ε_u is.
        assert!(teeth >= 2, "a softening saw-tooth needs at least two teeth");
        let envelope = 1.0 / (2.0 * law.area() * law.initial_slope());
        let limit = envelope * 2.0 * youngs_pa * gf_n_per_m / (strength_pa * strength_pa);
        if band_m >= limit {
            return Err(SawToothError::SnapBack {
                band_mm: band_m * 1e3,
                limit_mm: limit * 1e3,
                min_gf_n_per_m: strength_pa * strength_pa * band_m / (2.0 * youngs_pa * envelope),
            });
        }
        let target = gf_n_per_m / band_m;
        let eps0 = strength_pa / youngs_pa;
        let keep = 1.0 - max_drop;
        let build = |eps_u: f64| {
            let n = teeth as f64;
            // The secant factor of the envelope at the share x of its branch (1 at x = 0).
            let secant = |x: f64| law.strength_share(x) * eps0 / (eps0 + x * (eps_u - eps0));
            // The shares of the teeth: (k/N)³, with teeth between where a drop would exceed
            // the cap, each where the secant is `keep` times the last one's (s decreases in x).
            let mut shares = vec![0.0];
            for k in 1..teeth {
                let next = (k as f64 / n).powi(TOOTH_SPACING_POWER);
                loop {
                    let last = *shares.last().expect("tooth 0");
                    let floor = keep * secant(last);
                    if secant(next) >= floor {
                        break;
                    }
                    shares.push(share_at_secant(secant, last, next, floor));
                }
                shares.push(next);
            }
            let mut stiffness = Vec::with_capacity(shares.len() + 1);
            let mut strength = Vec::with_capacity(shares.len());
            for (k, &x) in shares.iter().enumerate() {
                // f/(E ε), the secant above written as the law always stored it, so that
                // without a cap the teeth are the old ones bit for bit.
                let eps = eps0 + x * (eps_u - eps0);
                let f = if k == 0 { strength_pa } else { strength_pa * law.strength_share(x) };
                // (Tooth 0 is the undamaged material, exactly.)
                stiffness.push(if k == 0 { 1.0 } else { f / (youngs_pa * eps) });
                strength.push(f);
            }
            stiffness.push(0.0);
            SawTooth { stiffness, strength_pa: strength, final_strain: eps_u }
        };
        // The teeth's dissipation grows with ε_u from ½ f_t ε_0 (ε_u = ε_0) without bound:
        // bisect for the target.
        let (mut lo, mut hi) = (eps0, 2.0 * target / strength_pa);
        while build(hi).energy_density(youngs_pa) < target {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if build(mid).energy_density(youngs_pa) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(build(0.5 * (lo + hi)))
    }

    /// This law up to its tooth `k` (the one a particle is on), then the envelope `law` of
    /// `wider` — the same phase and strength in a wider band — from the particle's present
    /// secant stiffness s_k on (docs/model.md §7.12): tooth k's strength moves down to `wider`'s
    /// envelope at s_k, and the teeth after are `wider`'s of lower stiffness. Damage never
    /// decreases and the teeth already dropped keep what they dissipated.
    pub fn continued(&self, k: usize, wider: &SawTooth, law: Softening, youngs_pa: f64) -> SawTooth {
        let s_k = self.stiffness[k];
        let strength_pa = self.strength_pa[0];
        let eps0 = strength_pa / youngs_pa;
        let eps_u = wider.final_strain;
        let secant = |x: f64| law.strength_share(x) * eps0 / (eps0 + x * (eps_u - eps0));
        let at_k = (strength_pa * law.strength_share(share_at_secant(secant, 0.0, 1.0, s_k))).min(self.strength_pa[k]);
        let j = wider.stiffness.iter().position(|&s| s < s_k).expect("a law ends at zero stiffness");
        let mut stiffness = self.stiffness[..=k].to_vec();
        stiffness.extend_from_slice(&wider.stiffness[j..]);
        let mut strength = self.strength_pa[..k].to_vec();
        strength.push(at_k);
        strength.extend_from_slice(&wider.strength_pa[j.min(wider.teeth())..]);
        SawTooth { stiffness, strength_pa: strength, final_strain: eps_u }
    }

    /// Number of teeth N.
    pub fn teeth(&self) -> usize {
        self.strength_pa.len()
    }

    /// The energy per unit volume (J/m³) a particle dissipates through all its teeth when each
    /// drop happens at its tooth's strength: Σ_k ½ (s_k − s_{k+1}) E ε_k², ε_k = f_k/(s_k E).
    pub fn energy_density(&self, youngs_pa: f64) -> f64 {
        self.remaining_energy_density(0, youngs_pa)
    }

    /// The energy per unit volume the teeth from `k` on would dissipate, each at its strength
    /// (what a softening particle that the cracks around it cut off is taken to release).
    pub fn remaining_energy_density(&self, k: usize, youngs_pa: f64) -> f64 {
        (k..self.teeth()).map(|t| self.drop_energy_density(t, self.strength_pa[t], youngs_pa)).sum()
    }

    /// The energy per unit volume dissipated by the drop from tooth `k` at maximum principal
    /// stress `sigma1_pa`: ½ (s_k − s_{k+1}) E ε², with the equivalent strain ε = σ1/(s_k E).
    pub fn drop_energy_density(&self, k: usize, sigma1_pa: f64, youngs_pa: f64) -> f64 {
        let eps = sigma1_pa / (self.stiffness[k] * youngs_pa);
        0.5 * (self.stiffness[k] - self.stiffness[k + 1]) * youngs_pa * eps * eps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mortar of docs/model.md §3 with G_f = 40 N/m.
    const E: f64 = 28e9;
    const FT: f64 = 2e6;
    const GF: f64 = 40.0;

    #[test]
    fn the_teeth_dissipate_the_fracture_energy_whatever_the_band() {
        for band in [1e-3, 0.5e-3, 0.25e-3] {
            for teeth in [2, 5, 20] {
                let law = SawTooth::linear_softening(E, FT, GF, band, teeth).unwrap();
                let per_area = law.energy_density(E) * band;
                assert!((per_area / GF - 1.0).abs() < 1e-9, "band {band}, {teeth} teeth: {per_area} J/m²");
                assert_eq!(law.teeth(), teeth);
                assert_eq!(law.stiffness[0], 1.0);
                assert_eq!(*law.stiffness.last().unwrap(), 0.0);
                assert_eq!(law.strength_pa[0], FT);
                // Damage only grows, strength only falls.
                assert!(law.stiffness.windows(2).all(|w| w[1] < w[0]));
                assert!(law.strength_pa.windows(2).all(|w| w[1] < w[0]));
            }
        }
        // With more teeth the envelope tends to the exact linear softening, ε_u = 2 G_f/(f_t h).
        let eps_u = 2.0 * GF / (FT * 0.5e-3);
        let off = |teeth: usize| {
            let law = SawTooth::linear_softening(E, FT, GF, 0.5e-3, teeth).unwrap();
            // Every peak on the envelope.
            for k in 1..law.teeth() {
                let eps = law.strength_pa[k] / (law.stiffness[k] * E);
                let envelope = FT * (law.final_strain - eps) / (law.final_strain - FT / E);
                assert!((law.strength_pa[k] / envelope - 1.0).abs() < 1e-9);
            }
            (law.final_strain / eps_u - 1.0).abs()
        };
        let (coarse, fine) = (off(10), off(1000));
        println!("ε_u off 2 G_f/(f_t h): {coarse:.2e} (10 teeth), {fine:.2e} (1000)");
        assert!(fine < 0.2 * coarse && fine < 0.02, "{coarse:.2e} → {fine:.2e}");
    }

    /// docs/model.md §7.10: the cubic spacing's first drop keeps less of the stress the finer
    /// the band (ε_0/ε_1, with ε_1 − ε_0 ∝ 1/h); with `max_drop` every drop but the last keeps
    /// at least 1 − max_drop of it at every band, the teeth still dissipate G_f, their peaks
    /// lie on the envelope and the cubic spacing's teeth are among them; the cap 1 adds none.
    #[test]
    fn a_drop_cap_bounds_every_drop_whatever_the_band() {
        const CAP: f64 = 0.5;
        let first_keep = |law: &SawTooth| law.stiffness[1] / law.stiffness[0];
        let mut uncapped_keeps = Vec::new();
        for band in [1e-3, 0.5e-3, 0.25e-3] {
            for softening in [Softening::Linear, Softening::Exponential] {
                let plain = SawTooth::softening(softening, E, FT, GF, band, 10, NO_DROP_CAP).unwrap();
                // Without a cap: the N teeth of the cubic spacing, none added.
                assert_eq!(plain.teeth(), 10);
                for k in 1..10 {
                    let eps = plain.strength_pa[k] / (plain.stiffness[k] * E);
                    let x = (eps - FT / E) / (plain.final_strain - FT / E);
                    assert!((x / (k as f64 / 10.0).powi(3) - 1.0).abs() < 1e-9, "tooth {k} at share {x}");
                }
                let capped = SawTooth::softening(softening, E, FT, GF, band, 10, CAP).unwrap();
                let per_area = capped.energy_density(E) * band;
                assert!((per_area / GF - 1.0).abs() < 1e-6, "band {band}: {per_area} J/m²");
                let n = capped.teeth();
                let worst = capped.stiffness[..n].windows(2).map(|w| w[1] / w[0]).fold(1.0, f64::min);
                assert!(worst >= 1.0 - CAP - 1e-9, "band {band} {softening:?}: a drop keeps {worst}");
                assert!(capped.stiffness.windows(2).all(|w| w[1] < w[0]));
                for k in 1..n {
                    let eps = capped.strength_pa[k] / (capped.stiffness[k] * E);
                    let x = (eps - FT / E) / (capped.final_strain - FT / E);
                    let envelope = FT * softening.strength_share(x);
                    assert!((capped.strength_pa[k] / envelope - 1.0).abs() < 1e-9, "tooth {k} off the envelope");
                }
                println!(
                    "band {} mm {softening:?}: first drop keeps {:.3} (cap {CAP}: {:.3}), {} teeth with the cap",
                    band * 1e3,
                    first_keep(&plain),
                    first_keep(&capped),
                    n
                );
                assert!(n > 10);
                if softening == Softening::Linear {
                    uncapped_keeps.push(first_keep(&plain));
                }
            }
        }
        assert!(uncapped_keeps.windows(2).all(|w| w[1] < w[0]), "{uncapped_keeps:?}");
    }

    /// The exponential envelope starts at f_t, ends at zero, has the area and initial slope
    /// its energy and snap-back bound use (against a midpoint sum and a difference quotient),
    /// and its teeth dissipate G_f whatever the band, their peaks on the envelope; it drops the
    /// strength faster at first than the linear envelope of the same G_f does.
    #[test]
    fn the_exponential_envelope_holds_the_fracture_energy_and_starts_steeper() {
        let law = Softening::Exponential;
        assert!((law.strength_share(0.0) - 1.0).abs() < 1e-15 && law.strength_share(1.0).abs() < 1e-15);
        let samples = 100_000;
        let area: f64 =
            (0..samples).map(|k| law.strength_share((k as f64 + 0.5) / samples as f64)).sum::<f64>() / samples as f64;
        assert!((area / law.area() - 1.0).abs() < 1e-8, "area {area} against {}", law.area());
        let slope = (1.0 - law.strength_share(1e-7)) / 1e-7;
        assert!((slope / law.initial_slope() - 1.0).abs() < 1e-5, "slope {slope} against {}", law.initial_slope());
        for band in [1e-3, 0.5e-3, 0.25e-3] {
            let saw = SawTooth::softening(law, E, FT, GF, band, 10, NO_DROP_CAP).unwrap();
            assert!((saw.energy_density(E) * band / GF - 1.0).abs() < 1e-9, "band {band}");
            assert!(saw.stiffness.windows(2).all(|w| w[1] < w[0]) && saw.strength_pa.windows(2).all(|w| w[1] < w[0]));
            let eps0 = FT / E;
            for k in 1..saw.teeth() {
                let eps = saw.strength_pa[k] / (saw.stiffness[k] * E);
                let x = (eps - eps0) / (saw.final_strain - eps0);
                assert!((saw.strength_pa[k] / (FT * law.strength_share(x)) - 1.0).abs() < 1e-9);
            }
            // Tooth 1 of both envelopes sits at the same share of the branch, (1/10)³.
            let linear = SawTooth::linear_softening(E, FT, GF, band, 10).unwrap();
            let opening = |s: &SawTooth| (s.strength_pa[1] / (s.stiffness[1] * E) - eps0) * band;
            let drop = |s: &SawTooth| (FT - s.strength_pa[1]) / opening(s);
            assert!(drop(&saw) > 1.5 * drop(&linear), "band {band}: {:e} against {:e} Pa/m", drop(&saw), drop(&linear));
        }
        // The snap-back bound: 2 E G_f / f_t² over 2 ∫g |g′(0)|.
        let limit_m = 2.0 * E * GF / (FT * FT) / (2.0 * law.area() * law.initial_slope());
        assert!(SawTooth::softening(law, E, FT, GF, 0.99 * limit_m, 10, NO_DROP_CAP).is_ok());
        assert!(SawTooth::softening(law, E, FT, GF, 1.01 * limit_m, 10, NO_DROP_CAP).is_err());
    }

    /// docs/model.md §7.12: a law continued on a wider band's envelope keeps the teeth already
    /// dropped, moves the present tooth's strength down onto the wider envelope at its secant,
    /// never raises the damage, and dissipates from there between what the narrow and the wide
    /// law would; continued on its own envelope it is itself.
    #[test]
    fn a_law_continued_on_a_wider_band_keeps_its_past_and_softens_faster() {
        for softening in [Softening::Linear, Softening::Exponential] {
            let narrow = SawTooth::softening(softening, E, FT, GF, 1e-3, 10, NO_DROP_CAP).unwrap();
            let wide = SawTooth::softening(softening, E, FT, GF, 3e-3, 10, NO_DROP_CAP).unwrap();
            let same = narrow.continued(4, &narrow, softening, E);
            assert_eq!(same.stiffness, narrow.stiffness);
            for (a, b) in same.strength_pa.iter().zip(&narrow.strength_pa) {
                assert!((a / b - 1.0).abs() < 1e-9, "{softening:?}: {a} against {b}");
            }
            for k in 1..narrow.teeth() {
                let law = narrow.continued(k, &wide, softening, E);
                assert_eq!(law.stiffness[..=k], narrow.stiffness[..=k], "{softening:?} k {k}: the past changed");
                assert_eq!(law.strength_pa[..k], narrow.strength_pa[..k]);
                assert!(law.stiffness.windows(2).all(|w| w[1] < w[0]), "{softening:?} k {k}: {:?}", law.stiffness);
                assert!(law.strength_pa.windows(2).all(|w| w[1] < w[0]), "{softening:?} k {k}: {:?}", law.strength_pa);
                assert_eq!(*law.stiffness.last().unwrap(), 0.0);
                // Tooth k's peak on the wider envelope at the present secant.
                let eps = law.strength_pa[k] / (law.stiffness[k] * E);
                let x = (eps - FT / E) / (wide.final_strain - FT / E);
                assert!((law.strength_pa[k] / (FT * softening.strength_share(x)) - 1.0).abs() < 1e-9);
                let rest = law.remaining_energy_density(k, E);
                assert!(rest < narrow.remaining_energy_density(k, E), "{softening:?} k {k}");
                let total = law.energy_density(E) / wide.energy_density(E);
                println!("{softening:?} continued at tooth {k}: {total:.4} of the wide law's energy");
                assert!(rest > 0.0 && total > 0.9 && total < narrow.energy_density(E) / wide.energy_density(E));
                // Widened after its first drop, a band dissipates the wide law's energy (measured
                // within 0.4 %): what the first tooth dropped at the narrow width is little.
                if k == 1 {
                    assert!((total - 1.0).abs() < 0.01, "{softening:?}: {total}");
                }
            }
        }
    }

    #[test]
    fn the_strength_law_dissipates_the_elastic_energy_at_its_strength() {
        let law = SawTooth::strength(FT);
        assert_eq!(law.teeth(), 1);
        let w = law.energy_density(E);
        assert!((w - FT * FT / (2.0 * E)).abs() < 1e-12 * w);
        // 0.036 J/m² for a 0.5 mm particle (docs/model.md §7): a thousandth of G_f.
        assert!((w * 0.5e-3 - 0.0357).abs() < 1e-3);
    }

    #[test]
    fn a_band_beyond_the_snap_back_limit_is_refused() {
        // 2 E G_f / f_t² = 560 mm for mortar; a weak, brittle phase brings it down to 0.2 mm.
        let err = SawTooth::linear_softening(E, 20e6, 0.1, 0.5e-3, 10).unwrap_err();
        assert!(err.to_string().contains("snap back"), "{err}");
        assert!(SawTooth::linear_softening(E, FT, GF, 0.5e-3, 10).is_ok());
    }
}
