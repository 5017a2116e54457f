//! The lattice disk and its ring of boundary particles (docs/model.md §1, §4).
//!
//! Real particles sit on the square lattice (i·dx, j·dx) with i² + j² ≤ (R/dx)²; at R = 50 mm
//! and dx = 0.5 mm that is the Gauss circle number N(100) = 31,417, the seed's particle count.
//! Boundary (ghost) particles continue the lattice outside r = R; they carry the boundary
//! humidity and take no part in the mechanics. The lattice may be turned against the scene by
//! `geometry.lattice_angle_deg` (docs/model.md §1): the disk and the aggregates stay where they
//! are, the lattice's axes make the angle θ with x and y.

use std::collections::HashMap;

/// Points binned in cells one radius wide: a point's neighbours within the radius lie in its
/// own cell and the eight around it.
pub(crate) struct CellGrid<'a> {
    points: &'a [[f64; 2]],
    radius: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl<'a> CellGrid<'a> {
    pub(crate) fn new(points: &'a [[f64; 2]], radius: f64) -> Self {
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, p) in points.iter().enumerate() {
            cells.entry(Self::cell(p, radius)).or_default().push(k);
        }
        CellGrid { points, radius, cells }
    }

    fn cell(p: &[f64; 2], radius: f64) -> (i64, i64) {
        ((p[0] / radius).floor() as i64, (p[1] / radius).floor() as i64)
    }

    /// The indices of the points within the radius of point k (k itself included).
    pub(crate) fn near(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        let p = self.points[k];
        let (cx, cy) = Self::cell(&p, self.radius);
        (cy - 1..=cy + 1)
            .flat_map(move |gy| (cx - 1..=cx + 1).map(move |gx| (gx, gy)))
            .flat_map(move |c| self.cells.get(&c).map_or(&[][..], |v| &v[..]).iter().copied())
            .filter(move |&q| {
                let d = [self.points[q][0] - p[0], self.points[q][1] - p[1]];
                d[0] * d[0] + d[1] * d[1] <= self.radius * self.radius
            })
    }
}

/// For each point, the indices of the points within `radius` (itself included).
pub(crate) fn neighbourhoods(points: &[[f64; 2]], radius: f64) -> Vec<Vec<usize>> {
    let grid = CellGrid::new(points, radius);
    (0..points.len()).map(|k| grid.near(k).collect()).collect()
}

/// The orientation of the particle lattice in the scene: its axes turned by θ from x and y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeFrame {
    angle_rad: f64,
    cos: f64,
    sin: f64,
}

impl LatticeFrame {
    /// The lattice along the scene's axes.
    pub const ALIGNED: LatticeFrame = LatticeFrame { angle_rad: 0.0, cos: 1.0, sin: 0.0 };

    pub fn turned(angle_rad: f64) -> Self {
        if angle_rad == 0.0 {
            return Self::ALIGNED;
        }
        LatticeFrame { angle_rad, cos: angle_rad.cos(), sin: angle_rad.sin() }
    }

    /// θ (rad).
    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }

    pub fn is_aligned(&self) -> bool {
        self.angle_rad == 0.0
    }

    /// A scene vector in the lattice's axes (turned by −θ).
    #[inline]
    pub fn to_lattice(&self, v: [f64; 2]) -> [f64; 2] {
        if self.is_aligned() {
            return v;
        }
        [self.cos * v[0] + self.sin * v[1], -self.sin * v[0] + self.cos * v[1]]
    }

    /// A lattice vector in the scene's axes (turned by θ).
    #[inline]
    pub fn to_scene(&self, v: [f64; 2]) -> [f64; 2] {
        if self.is_aligned() {
            return v;
        }
        [self.cos * v[0] - self.sin * v[1], self.sin * v[0] + self.cos * v[1]]
    }
}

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
    /// The lattice's orientation in the scene.
    pub frame: LatticeFrame,
}

impl ParticleSet {
    /// Builds the lattice disk of `radius` with spacing `dx`, plus a ring of boundary particles
    /// reaching `ring_thickness` beyond the surface (0 for none).
    pub fn lattice_disk(radius: f64, dx: f64, ring_thickness: f64) -> Self {
        Self::turned_lattice_disk(radius, dx, ring_thickness, LatticeFrame::ALIGNED)
    }

    /// The lattice disk with the lattice turned by `frame`: a disk is the same set of lattice
    /// points in any orientation, so the points are found on the lattice and then turned.
    pub fn turned_lattice_disk(radius: f64, dx: f64, ring_thickness: f64, frame: LatticeFrame) -> Self {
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
                let [px, py] = frame.to_scene([i as f64 * dx, j as f64 * dx]);
                if inside(i, j, n_r) {
                    x.push(px);
                    y.push(py);
                } else if ring_thickness > 0.0 && inside(i, j, outer) {
                    bx.push(px);
                    by.push(py);
                }
            }
        }
        let n_real = x.len();
        x.extend(bx);
        y.extend(by);
        ParticleSet { x, y, n_real, dx, radius, ring_thickness, frame }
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
        ParticleSet { x, y, n_real, dx, radius: 0.5 * length, ring_thickness: 0.0, frame: LatticeFrame::ALIGNED }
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

    /// Moves every particle off its lattice point by an offset drawn uniformly from
    /// [−f·dx, f·dx]² in the lattice's axes (docs/model.md §1), from a ChaCha8 stream of `seed`,
    /// so that no direction of the lattice is preferred. A real particle stays inside the disk
    /// and a boundary particle outside it: a draw that would cross the surface is drawn again
    /// (a few times, then the particle stays on its lattice point). f < ½ keeps every particle
    /// in its own lattice cell.
    pub fn jitter(&mut self, fraction: f64, seed: u64) {
        use rand_chacha::rand_core::SeedableRng;
        const REDRAWS: usize = 8;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let reach = fraction * self.dx;
        for i in 0..self.len() {
            let real = self.is_real(i);
            for _ in 0..REDRAWS {
                let (a, b) = (super::meso::open_unit(&mut rng), super::meso::open_unit(&mut rng));
                let [ox, oy] = self.frame.to_scene([(2.0 * a - 1.0) * reach, (2.0 * b - 1.0) * reach]);
                let (x, y) = (self.x[i] + ox, self.y[i] + oy);
                let r = (x * x + y * y).sqrt();
                if (real && r <= self.radius) || (!real && r > self.radius) {
                    (self.x[i], self.y[i]) = (x, y);
                    break;
                }
            }
        }
    }

    /// Particle `i`'s position in lattice spacings along the lattice's axes (whole numbers
    /// on the disk's lattice, up to rounding).
    pub fn lattice_coords(&self, i: usize) -> [f64; 2] {
        let [u, v] = self.frame.to_lattice([self.x[i], self.y[i]]);
        [u / self.dx, v / self.dx]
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
    fn a_turned_lattice_is_the_same_disk_turned() {
        let aligned = ParticleSet::lattice_disk(0.01, 0.001, 0.003);
        let frame = LatticeFrame::turned(30f64.to_radians());
        let turned = ParticleSet::turned_lattice_disk(0.01, 0.001, 0.003, frame);
        assert_eq!((aligned.n_real, aligned.len()), (turned.n_real, turned.len()));
        for i in 0..aligned.len() {
            assert!((aligned.radius_of(i) - turned.radius_of(i)).abs() < 1e-15);
            let [u, v] = turned.lattice_coords(i);
            assert!((u - aligned.x[i] / 0.001).abs() < 1e-9 && (v - aligned.y[i] / 0.001).abs() < 1e-9);
        }
        // The point one spacing along the lattice's first axis lies at 30° in the scene.
        let k = (0..turned.len()).find(|&i| aligned.x[i] == 0.001 && aligned.y[i] == 0.0).unwrap();
        assert!((turned.y[k].atan2(turned.x[k]).to_degrees() - 30.0).abs() < 1e-9);
    }

    #[test]
    fn jitter_moves_each_particle_within_its_cell_and_keeps_the_sides() {
        let lattice = ParticleSet::turned_lattice_disk(0.01, 0.001, 0.003, LatticeFrame::turned(0.3));
        let mut a = lattice.clone();
        a.jitter(0.3, 7);
        let mut b = lattice.clone();
        b.jitter(0.3, 7);
        assert_eq!((&a.x, &a.y), (&b.x, &b.y), "the same seed gives the same offsets");
        let mut largest = 0.0f64;
        let mut moved = 0;
        for i in 0..a.len() {
            let [u, v] = a.lattice_coords(i);
            let [u0, v0] = lattice.lattice_coords(i);
            assert!((u - u0).abs() <= 0.3 + 1e-9 && (v - v0).abs() <= 0.3 + 1e-9);
            assert_eq!((u.round(), v.round()), (u0.round(), v0.round()));
            assert_eq!(a.is_real(i), a.radius_of(i) <= 0.01 + 1e-15);
            largest = largest.max((u - u0).abs());
            moved += (u != u0) as usize;
        }
        assert!(largest > 0.25 && moved > a.len() * 95 / 100, "largest {largest}, moved {moved}");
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
