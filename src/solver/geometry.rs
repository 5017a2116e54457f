//! The lattice disk and its ring of boundary particles (docs/model.md §1, §4).
//!
//! Real particles sit on the square lattice (i·dx, j·dx) with i² + j² ≤ (R/dx)²; at R = 50 mm
//! and dx = 0.5 mm that is the Gauss circle number N(100) = 31,417, the seed's particle count.
//! Boundary (ghost) particles continue the lattice outside r = R; they carry the boundary
//! humidity and take no part in the mechanics.

/// Positions of all particles, real first (`0..n_real`), then boundary (`n_real..`).
#[derive(Clone, Debug)]
pub struct ParticleSet {
    /// x coordinate (m).
    pub x: Vec<f64>,
    /// y coordinate (m).
    pub y: Vec<f64>,
    /// Number of real (material) particles; indices below this are real.
    pub n_real: usize,
    /// Lattice spacing (m).
    pub dx: f64,
    /// Disk radius R (m).
    pub radius: f64,
    /// Thickness of the boundary ring beyond R (m); 0 when there is none.
    pub ring_thickness: f64,
}

impl ParticleSet {
    /// Builds the lattice disk of `radius` with spacing `dx`, plus a ring of boundary particles
    /// reaching `ring_thickness` beyond the surface (0 for none).
    pub fn lattice_disk(radius: f64, dx: f64, ring_thickness: f64) -> Self {
        let n_r = radius / dx;
        let outer = (radius + ring_thickness) / dx;
        let reach = outer.ceil() as i64 + 1;
        // A relative tolerance so that R/dx = 100 counts the lattice points on the circle itself.
        let inside = |i: i64, j: i64, rr: f64| ((i * i + j * j) as f64) <= rr * rr * (1.0 + 1e-12);
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut bx = Vec::new();
        let mut by = Vec::new();
        for j in -reach..=reach {
            for i in -reach..=reach {
                if inside(i, j, n_r) {
                    x.push(i as f64 * dx);
                    y.push(j as f64 * dx);
                } else if ring_thickness > 0.0 && inside(i, j, outer) {
                    bx.push(i as f64 * dx);
                    by.push(j as f64 * dx);
                }
            }
        }
        let n_real = x.len();
        x.extend(bx);
        y.extend(by);
        ParticleSet { x, y, n_real, dx, radius, ring_thickness }
    }

    /// The lattice strip of docs/model.md §7.4: particles at (i·dx, (j + ½)·dx − W/2) with
    /// |x| ≤ L/2 and 0 ≤ j < W/dx, so that a column stands at mid-length and a cut across the
    /// strip is W long whatever dx is. `width` must be a whole number of spacings. No boundary
    /// particles (the strip's humidity is prescribed). `radius` is the scene's reach from its
    /// centre, L/2.
    pub fn lattice_strip(length: f64, width: f64, dx: f64) -> Self {
        let rows = (width / dx).round() as i64;
        let half_columns = ((0.5 * length / dx) * (1.0 + 1e-12)).floor() as i64;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for j in 0..rows {
            for i in -half_columns..=half_columns {
                x.push(i as f64 * dx);
                y.push((j as f64 + 0.5) * dx - 0.5 * width);
            }
        }
        let n_real = x.len();
        ParticleSet { x, y, n_real, dx, radius: 0.5 * length, ring_thickness: 0.0 }
    }

    /// Total particle count, real and boundary.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Number of boundary particles.
    pub fn n_boundary(&self) -> usize {
        self.len() - self.n_real
    }

    /// Particle volume per unit thickness, V = dx² (m²).
    pub fn volume(&self) -> f64 {
        self.dx * self.dx
    }

    /// Distance of particle `i` from the disk centre (m).
    pub fn radius_of(&self, i: usize) -> f64 {
        (self.x[i] * self.x[i] + self.y[i] * self.y[i]).sqrt()
    }

    pub fn is_real(&self, i: usize) -> bool {
        i < self.n_real
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_circle_numbers() {
        // N(r) for small r: 1, 5, 13, 29, 49, 81 (OEIS A000328).
        for (r, n) in [(1, 5), (2, 13), (3, 29), (4, 49), (5, 81)] {
            let p = ParticleSet::lattice_disk(r as f64 * 0.1, 0.1, 0.0);
            assert_eq!(p.n_real, n, "r = {r}");
        }
    }

    #[test]
    fn the_strip_has_a_middle_column_and_its_width_in_rows() {
        for dx in [1e-3, 0.5e-3, 0.25e-3] {
            let p = ParticleSet::lattice_strip(0.05, 0.01, dx);
            let rows = (0.01 / dx).round() as usize;
            assert_eq!(p.n_real % rows, 0);
            assert_eq!(p.x.iter().filter(|&&x| x == 0.0).count(), rows, "dx {dx}");
            let top = p.y.iter().cloned().fold(f64::MIN, f64::max);
            assert!((top + 0.5 * dx - 0.005).abs() < 1e-12, "dx {dx}: top row at {top}");
            assert!(p.x.iter().all(|x| x.abs() <= 0.025 + 1e-12));
        }
    }

    #[test]
    fn ring_lies_outside_the_surface() {
        let p = ParticleSet::lattice_disk(0.01, 0.001, 0.003);
        for i in 0..p.len() {
            let r = p.radius_of(i);
            if p.is_real(i) {
                assert!(r <= 0.01 + 1e-12);
            } else {
                assert!(r > 0.01 && r <= 0.013 + 1e-12);
            }
        }
        assert!(p.n_boundary() > 0);
    }
}
