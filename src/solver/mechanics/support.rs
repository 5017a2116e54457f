//! A sliding core: the ring's steel as a radial support of the mortar's inner face
//! (docs/model.md §7.5).
//!
//! The core's particles leave the mechanics (held at zero, every pair to them cut) and the
//! mortar particles of the face rest on radial springs that stand for the core: a solid disk of
//! radius a under a uniform pressure p moves its surface inwards by p a (1 + ν)(1 − 2ν)/E in
//! plane strain, a stiffness of 2(λ + μ)/a per unit area. The springs carry no shear, so the
//! annulus can slide round its core: its rigid rotation is the one motion the energy does not see.

/// The core a sliding ring rests on, as the scene gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoreSupport {
    /// Centre of the core (m).
    pub centre: [f64; 2],
    /// Radius a of the core (m).
    pub radius_m: f64,
    /// Radial stiffness of the core per unit area of its surface, 2(λ + μ)/a (Pa/m).
    pub stiffness_pa_per_m: f64,
}

impl CoreSupport {
    /// The support of a solid core of Young's modulus `youngs_pa` and Poisson ratio `poisson`
    /// (plane strain: 2(λ + μ) = E / ((1 + ν)(1 − 2ν))).
    pub fn solid(centre: [f64; 2], radius_m: f64, youngs_pa: f64, poisson: f64) -> Self {
        let stiffness_pa_per_m = youngs_pa / ((1.0 + poisson) * (1.0 - 2.0 * poisson)) / radius_m;
        CoreSupport { centre, radius_m, stiffness_pa_per_m }
    }
}

/// How far from the core's circle a particle may hold a point of it, in spacings.
const NEAR_SPACINGS: f64 = 2.0;

/// Points of the circle sampled per spacing of its length, to share it out among the face's
/// particles (the shares' rounding is 1/64 of a spacing at the ends of each share).
const SAMPLES_PER_SPACING: usize = 64;

/// The springs of the face particles: k_i n_i n_iᵀ with k_i the core's stiffness per area times
/// the particle's share of the face.
pub(super) struct Support {
    /// The face particles, and per particle the spring's block [xx, xy, yy] (zero off the face).
    face: Vec<u32>,
    blocks: Vec<[f64; 3]>,
}

impl Support {
    /// The face: each point of the core's circle is held by the particle of the body nearest
    /// to it, which on a lattice is the particle whose cell the point lies in (a cut cell of
    /// the core's surface, or on the lattice's staircase the mortar particle beside it); a
    /// particle takes the arc of the circle it holds, so the shares sum to the circumference
    /// whatever the lattice. Its spring acts along its own radial direction, so that a
    /// rotation about the centre loads none.
    pub(super) fn new(pos: &[[f64; 2]], held: &[bool], core: CoreSupport, dx: f64) -> Self {
        use std::f64::consts::TAU;
        let [cx, cy] = core.centre;
        let a = core.radius_m;
        // The nearest body particle to a point of the circle lies within a cell's diagonal of
        // the circle (a staircase's mortar row is at most that far out).
        let mut near: Vec<(f64, usize)> = (0..pos.len())
            .filter(|&i| !held[i])
            .filter_map(|i| {
                let (rx, ry) = (pos[i][0] - cx, pos[i][1] - cy);
                ((rx.hypot(ry) - a).abs() < NEAR_SPACINGS * dx).then(|| (ry.atan2(rx), i))
            })
            .collect();
        near.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut arc = vec![0.0; pos.len()];
        if !near.is_empty() {
            let samples = ((TAU * a / dx).ceil() as usize * SAMPLES_PER_SPACING).max(1);
            let window = NEAR_SPACINGS * dx / a;
            for k in 0..samples {
                let phi = -std::f64::consts::PI + TAU * (k as f64 + 0.5) / samples as f64;
                let point = [cx + a * phi.cos(), cy + a * phi.sin()];
                let distance = |i: usize| (pos[i][0] - point[0]).hypot(pos[i][1] - point[1]);
                // The candidates within the angular window, the list taken as a circle (a window
                // past ±π goes on at the other end).
                let lo = near.partition_point(|c| c.0 < phi - window);
                let hi = near.partition_point(|c| c.0 <= phi + window);
                let after_pi = near.partition_point(|c| c.0 < phi + window - TAU);
                let before_pi = near.partition_point(|c| c.0 <= phi - window + TAU);
                let nearest = near[lo..hi]
                    .iter()
                    .chain(&near[..after_pi])
                    .chain(&near[before_pi.max(hi)..])
                    .map(|c| c.1)
                    .min_by(|&i, &j| distance(i).total_cmp(&distance(j)));
                if let Some(i) = nearest {
                    arc[i] += TAU * a / samples as f64;
                }
            }
        }
        let mut blocks = vec![[0.0; 3]; pos.len()];
        let mut face = Vec::new();
        for (i, &length) in arc.iter().enumerate().filter(|(_, &l)| l > 0.0) {
            let (rx, ry) = (pos[i][0] - cx, pos[i][1] - cy);
            let r = rx.hypot(ry);
            let (c, s) = (rx / r, ry / r);
            let k_i = core.stiffness_pa_per_m * length;
            blocks[i] = [k_i * c * c, k_i * c * s, k_i * s * s];
            face.push(i as u32);
        }
        Support { face, blocks }
    }

    /// The face particles.
    #[cfg(test)]
    pub(super) fn face(&self) -> &[u32] {
        &self.face
    }

    /// Adds the springs' forces k_i n_i (n_i · u_i) to `out`.
    pub(super) fn add_forces(&self, u: &[[f64; 2]], out: &mut [[f64; 2]]) {
        for &i in &self.face {
            let (i, b) = (i as usize, self.blocks[i as usize]);
            out[i][0] += b[0] * u[i][0] + b[1] * u[i][1];
            out[i][1] += b[1] * u[i][0] + b[2] * u[i][1];
        }
    }

    /// Adds particle k's spring to its 2×2 diagonal block `d` ([xx, xy, yy]).
    pub(super) fn add_to_diagonal(&self, k: usize, d: &mut [f64; 3]) {
        let b = self.blocks[k];
        d[0] += b[0];
        d[1] += b[1];
        d[2] += b[2];
    }

    /// The springs' elastic energy ½ Σ k_i (n_i · u_i)² (J per m of thickness).
    #[cfg(test)]
    fn energy(&self, u: &[[f64; 2]]) -> f64 {
        self.face
            .iter()
            .map(|&i| {
                let (b, v) = (self.blocks[i as usize], u[i as usize]);
                0.5 * (b[0] * v[0] * v[0] + 2.0 * b[1] * v[0] * v[1] + b[2] * v[1] * v[1])
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shares of a face on a square lattice sum to the circumference, and the springs'
    /// resultant under a uniform radial displacement is the core's pressure over its surface.
    #[test]
    fn a_faces_springs_add_up_to_the_cores_stiffness() {
        let dx = 1e-3;
        let a = 30.3e-3;
        let pos: Vec<[f64; 2]> =
            (-50..=50).flat_map(|i| (-50..=50).map(move |j| [i as f64 * dx, j as f64 * dx])).collect();
        let held: Vec<bool> = pos.iter().map(|p| p[0].hypot(p[1]) < a).collect();
        let core = CoreSupport::solid([0.0, 0.0], a, 200e9, 0.3);
        let s = Support::new(&pos, &held, core, dx);
        assert!(s.face().len() > 150, "{} face particles", s.face().len());
        // k n nᵀ has trace k: the traces sum to the stiffness per area times 2πa.
        let total: f64 = s.face().iter().map(|&i| s.blocks[i as usize][0] + s.blocks[i as usize][2]).sum();
        let expected = core.stiffness_pa_per_m * std::f64::consts::TAU * a;
        assert!((total / expected - 1.0).abs() < 1e-12, "springs sum to {total:e}, core {expected:e}");
        // u = −δ n everywhere on the face: Σ k_i δ² / 2 = (stiffness · 2πa) δ² / 2.
        let delta = 1e-6;
        let u: Vec<[f64; 2]> = pos
            .iter()
            .map(|p| {
                let r = p[0].hypot(p[1]).max(1e-12);
                [-delta * p[0] / r, -delta * p[1] / r]
            })
            .collect();
        let energy = s.energy(&u);
        assert!((energy / (0.5 * expected * delta * delta) - 1.0).abs() < 1e-12);
        // No shear: a rigid rotation loads no spring.
        let rotation: Vec<[f64; 2]> = pos.iter().map(|p| [-1e-3 * p[1], 1e-3 * p[0]]).collect();
        let mut out = vec![[0.0; 2]; pos.len()];
        s.add_forces(&rotation, &mut out);
        let largest = out.iter().map(|f| f[0].hypot(f[1])).fold(0.0, f64::max);
        assert!(largest < 1e-9 * core.stiffness_pa_per_m * a * dx * 1e-3 * a, "rotation loads a spring: {largest:e}");
    }
}
