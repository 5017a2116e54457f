//! What the crack skeleton says about the cracks' shape (docs/model.md §7.6): their direction
//! against the lattice's axes, their opening from the displacement jump across them, and
//! whether the cracks that reach the surface run radially. Every length here is in metres,
//! none a multiple of the particle spacing.

use std::collections::HashMap;

use super::cracks::CrackAnalysis;
use super::geometry::{neighbourhoods, ParticleSet};
use super::meso::Phase;

/// Radius of the skeleton neighbourhood whose principal axis gives the crack's local direction
/// (m). A digitised line resolves its direction to about dx over its length, so a short piece
/// of skeleton reads as a lattice axis or diagonal whatever its true direction; measured on
/// straight cracks at 36 directions (`evenly_spread_directions_read_as_even`), 4 mm with the
/// condition below reads an even spread as even at dx = 1, 0.5 and 0.25 mm, where 2 mm read
/// 29–43 % of it on the axes at dx = 1 mm.
pub const DIRECTION_RADIUS_M: f64 = 4e-3;
/// A direction is read only where the crack runs through its neighbourhood: at least this
/// share of the neighbourhood's diameter of skeleton inside it (not near a crack's end, not on
/// a crack shorter than 7 mm, whose digitised direction is not resolved).
pub const DIRECTION_SPAN: f64 = 0.9;
/// Skeleton closer than this to the surface is left out of the orientation histogram (m): the
/// peripheral cracks follow the circle, whose directions are spread evenly by construction.
pub const SURFACE_BAND_M: f64 = 2e-3;
/// A direction within this of a lattice axis counts as on the axis (degrees). An isotropic
/// pattern puts 2·10/90 = 22.2 % of its length there.
pub const ON_AXIS_DEG: f64 = 10.0;
/// Width of the orientation histogram's bins (degrees, over 0–180).
pub const BIN_DEG: f64 = 10.0;
/// How far the opening is looked for either side of the skeleton (m): the half-thickness of
/// the thickest band the crack analysis meets.
pub const OPENING_REACH_M: f64 = 5e-3;
/// A surface crack runs radially when its radial extent is at least cos 30° of its skeleton
/// length (a straight crack within 30° of the radius).
pub const RADIAL_COS: f64 = 0.866_025_403_784_438_6;

/// The shape measures of the counted cracks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrackShape {
    /// Skeleton length of the interior mortar cracks by direction against the lattice's first
    /// axis, in bins of `BIN_DEG` from 0° (m).
    pub orientation_m: Vec<f64>,
    /// Share of that length within `ON_AXIS_DEG` of a lattice axis (0.222 when isotropic).
    pub on_lattice_axes: f64,
    /// Crack opening: the skeleton-length-weighted mean over the counted cracks, and the largest
    /// local opening (averaged over `DIRECTION_RADIUS_M` of skeleton) (m).
    pub width_mean_m: f64,
    pub width_max_m: f64,
    /// Counted cracks that reach the surface, those of them that run radially, and those that
    /// reach an aggregate too (in the restrained ring: the through-cracks from surface to core).
    pub surface_cracks: usize,
    pub radial_surface_cracks: usize,
    pub surface_to_aggregate_cracks: usize,
    /// Dominant cracks, and those of them that contain or border an ITZ particle (the seed's
    /// §5.1: dominant cracks "connected to the transition layer").
    pub dominant_cracks: usize,
    pub dominant_touching_itz: usize,
    /// The dominant cracks' skeleton length together (m).
    pub dominant_skeleton_m: f64,
    /// Cracks that cross the circle r = `across_m` of [`measure`] (the restrained ring's
    /// through-cracks, counted at mid-annulus), when asked for.
    pub crossing_cracks: Option<usize>,
}

/// Half-width of the band around the circle in which the skeleton's crossings are counted (m).
pub const CROSSING_BAND_M: f64 = 1e-3;

/// A point set's principal direction (rad in [0, π)) and how elongated it is (the larger
/// eigenvalue's share of the trace; 0.5 for a round cloud, 1 for a line). `None` with fewer
/// than two points.
fn principal_axis(points: &[[f64; 2]]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        cxx += dx * dx;
        cyy += dy * dy;
        cxy += dx * dy;
    }
    let trace = cxx + cyy;
    if trace <= 0.0 {
        return None;
    }
    let spread = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let angle = (0.5 * (2.0 * cxy).atan2(cxx - cyy)).rem_euclid(std::f64::consts::PI);
    Some((angle, (0.5 * trace + spread) / trace))
}

/// The shape of the counted cracks of `analysis`. `displacement` and `shrinkage` (the free
/// isotropic contraction α(h0 − h)) are those of the real particles.
pub fn measure(
    particles: &ParticleSet,
    phases: &[Phase],
    analysis: &CrackAnalysis,
    displacement: &[[f64; 2]],
    shrinkage: &[f64],
    across_m: Option<f64>,
    adjacency_m: f64,
) -> CrackShape {
    let n = particles.n_real;
    let pos = |i: u32| [particles.x[i as usize], particles.y[i as usize]];
    let bins = (180.0 / BIN_DEG).round() as usize;
    let mut shape = CrackShape { orientation_m: vec![0.0; bins], ..Default::default() };
    // The particle at each lattice cell, and the crack each particle belongs to.
    let cell_of = |p: [f64; 2]| {
        let [u, v] = particles.frame.to_lattice(p);
        ((u / particles.dx).round() as i64, (v / particles.dx).round() as i64)
    };
    let at: HashMap<(i64, i64), u32> = (0..n as u32).map(|i| (cell_of(pos(i)), i)).collect();
    let mut crack_of = vec![u32::MAX; n];
    for (k, c) in analysis.cracks.iter().enumerate() {
        for &i in &c.particles {
            crack_of[i as usize] = k as u32;
        }
    }
    let lattice_deg = particles.frame.angle_rad().to_degrees();
    let (mut width_sum, mut width_length) = (0.0, 0.0);
    for (k, crack) in analysis.cracks.iter().enumerate().filter(|(_, c)| c.counted) {
        let points: Vec<[f64; 2]> = crack.skeleton.iter().map(|&(i, _)| pos(i)).collect();
        let near = neighbourhoods(&points, DIRECTION_RADIUS_M);
        let mut local_width = vec![None; points.len()];
        for (s, &(i, length)) in crack.skeleton.iter().enumerate() {
            let around: Vec<[f64; 2]> = near[s].iter().map(|&q| points[q]).collect();
            let Some((direction, _)) = principal_axis(&around) else { continue };
            let r = particles.radius_of(i as usize);
            let span: f64 = near[s].iter().map(|&q| crack.skeleton[q].1).sum();
            let resolved = span >= DIRECTION_SPAN * 2.0 * DIRECTION_RADIUS_M;
            if resolved && phases[i as usize] == Phase::Mortar && r < particles.radius - SURFACE_BAND_M {
                let against = (direction.to_degrees() - lattice_deg).rem_euclid(180.0);
                shape.orientation_m[((against / BIN_DEG) as usize).min(bins - 1)] += length;
            }
            // The opening: the jump of the normal displacement between the first particles
            // outside the crack on either side, less the free shrinkage between them.
            let normal = [-direction.sin(), direction.cos()];
            let side = |sign: f64| -> Option<u32> {
                let steps = (OPENING_REACH_M / (0.5 * particles.dx)).ceil() as usize;
                (1..=steps).find_map(|t| {
                    let d = sign * t as f64 * 0.5 * particles.dx;
                    let q = *at.get(&cell_of([points[s][0] + d * normal[0], points[s][1] + d * normal[1]]))?;
                    (crack_of[q as usize] != k as u32).then_some(q)
                })
            };
            if let (Some(a), Some(b)) = (side(-1.0), side(1.0)) {
                let (pa, pb) = (pos(a), pos(b));
                let across = (pb[0] - pa[0]) * normal[0] + (pb[1] - pa[1]) * normal[1];
                let (ua, ub) = (displacement[a as usize], displacement[b as usize]);
                let jump = (ub[0] - ua[0]) * normal[0] + (ub[1] - ua[1]) * normal[1];
                let free = -0.5 * (shrinkage[a as usize] + shrinkage[b as usize]) * across;
                local_width[s] = Some((jump - free).max(0.0));
            }
        }
        for (s, &(_, length)) in crack.skeleton.iter().enumerate() {
            if let Some(w) = local_width[s] {
                width_sum += w * length;
                width_length += length;
            }
            let measured: Vec<f64> = near[s].iter().filter_map(|&q| local_width[q]).collect();
            if !measured.is_empty() {
                let mean = measured.iter().sum::<f64>() / measured.len() as f64;
                shape.width_max_m = shape.width_max_m.max(mean);
            }
        }
        if crack.dominant {
            shape.dominant_cracks += 1;
            shape.dominant_touching_itz += crack.touches_itz as usize;
            shape.dominant_skeleton_m += crack.skeleton_m;
        }
        if crack.reaches_surface {
            shape.surface_cracks += 1;
            shape.surface_to_aggregate_cracks += crack.touches_aggregate as usize;
            let (lo, hi) = crack.skeleton.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &(i, _)| {
                let r = particles.radius_of(i as usize);
                (lo.min(r), hi.max(r))
            });
            if crack.skeleton_m > 0.0 && hi - lo >= RADIAL_COS * crack.skeleton_m {
                shape.radial_surface_cracks += 1;
            }
        }
    }
    let total: f64 = shape.orientation_m.iter().sum();
    if total > 0.0 {
        let on_axis: f64 = shape
            .orientation_m
            .iter()
            .enumerate()
            .filter(|&(b, _)| {
                let centre = (b as f64 + 0.5) * BIN_DEG;
                let off = centre.rem_euclid(90.0);
                off.min(90.0 - off) < ON_AXIS_DEG
            })
            .map(|(_, &w)| w)
            .sum();
        shape.on_lattice_axes = on_axis / total;
    }
    if width_length > 0.0 {
        shape.width_mean_m = width_sum / width_length;
    }
    shape.crossing_cracks = across_m.map(|r_c| crossings(particles, analysis, r_c, adjacency_m));
    shape
}

/// The separate runs of counted-crack skeleton through the band |r − r_c| ≤ `CROSSING_BAND_M`:
/// skeleton particles there, joined when closer than the crack adjacency `adjacency_m`.
fn crossings(particles: &ParticleSet, analysis: &CrackAnalysis, r_c: f64, adjacency_m: f64) -> usize {
    let points: Vec<[f64; 2]> = analysis
        .cracks
        .iter()
        .filter(|c| c.counted)
        .flat_map(|c| c.skeleton.iter().map(|&(i, _)| i as usize))
        .filter(|&i| (particles.radius_of(i) - r_c).abs() <= CROSSING_BAND_M)
        .map(|i| [particles.x[i], particles.y[i]])
        .collect();
    let near = neighbourhoods(&points, adjacency_m);
    let mut run_of = vec![usize::MAX; points.len()];
    let mut runs = 0;
    for start in 0..points.len() {
        if run_of[start] != usize::MAX {
            continue;
        }
        let mut stack = vec![start];
        run_of[start] = runs;
        while let Some(k) = stack.pop() {
            for &q in &near[k] {
                if run_of[q] == usize::MAX {
                    run_of[q] = runs;
                    stack.push(q);
                }
            }
        }
        runs += 1;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::cracks::analyse;
    use crate::solver::geometry::LatticeFrame;
    use crate::solver::neighbours::NeighbourList;

    const DX: f64 = 0.5e-3;
    const R: f64 = 20e-3;

    /// A straight crack one particle wide at `deg` through (x0, y0), `half` long each side, in a
    /// mortar disk at spacing `dx` whose lattice is turned by `lattice_deg`; the two sides pulled apart by
    /// `opening` across it on top of a uniform free contraction `shrinkage`.
    fn straight_crack(
        dx: f64,
        lattice_deg: f64,
        deg: f64,
        from: [f64; 2],
        half: f64,
        opening: f64,
        shrinkage: f64,
    ) -> CrackShape {
        let p = ParticleSet::turned_lattice_disk(R, dx, 0.0, LatticeFrame::turned(lattice_deg.to_radians()));
        let adjacency = NeighbourList::build(&p.x, &p.y, 1.5 * dx);
        let phases = vec![Phase::Mortar; p.n_real];
        let (t, n) =
            ([deg.to_radians().cos(), deg.to_radians().sin()], [-deg.to_radians().sin(), deg.to_radians().cos()]);
        // The digital line one cell thick: within half a cell of the line along its steeper
        // lattice direction.
        let a = (deg - lattice_deg).to_radians();
        let thickness = 0.5 * dx * a.cos().abs().max(a.sin().abs());
        let along = |i: usize| (p.x[i] - from[0]) * t[0] + (p.y[i] - from[1]) * t[1];
        let across = |i: usize| (p.x[i] - from[0]) * n[0] + (p.y[i] - from[1]) * n[1];
        let failed: Vec<bool> =
            (0..p.n_real).map(|i| along(i).abs() <= half && across(i).abs() <= thickness * (1.0 + 1e-9)).collect();
        let analysis = analyse(&p, &adjacency, &phases, &failed, 1e-3, 10e-3);
        let displacement: Vec<[f64; 2]> = (0..p.n_real)
            .map(|i| {
                let side = 0.5 * opening * across(i).signum();
                [side * n[0] - shrinkage * p.x[i], side * n[1] - shrinkage * p.y[i]]
            })
            .collect();
        measure(&p, &phases, &analysis, &displacement, &vec![shrinkage; p.n_real], Some(10e-3), 1.5 * p.dx)
    }

    #[test]
    fn a_straight_crack_opens_by_its_jump_and_points_its_way() {
        // (lattice angle, crack angle, on the lattice's axes?)
        for (lattice, crack, on_axis) in [
            (0.0, 0.0, true),
            (0.0, 25.0, false),
            (0.0, 45.0, false),
            (30.0, 30.0, true),
            (30.0, 120.0, true),
            (30.0, 0.0, false),
        ] {
            let shape = straight_crack(DX, lattice, crack, [0.0, 0.0], 8e-3, 20e-6, 2e-4);
            let total: f64 = shape.orientation_m.iter().sum();
            let peak = shape.orientation_m.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
            println!(
                "lattice {lattice}°, crack {crack}°: {total:.4} m, peak bin {peak}, on axes {:.2}, width {:.2} / {:.2} µm",
                shape.on_lattice_axes,
                shape.width_mean_m * 1e6,
                shape.width_max_m * 1e6
            );
            let against = (crack - lattice).rem_euclid(180.0);
            // The peak bin holds the crack's direction (an axis lies on a bin edge: either side).
            let off = ((peak as f64 + 0.5) * BIN_DEG - against).rem_euclid(180.0);
            assert!(off.min(180.0 - off) <= 0.5 * BIN_DEG + 1e-6, "lattice {lattice}, crack {crack}: bin {peak}");
            assert_eq!(shape.on_lattice_axes > 0.9, on_axis, "lattice {lattice}, crack {crack}");
            assert!(shape.on_lattice_axes > 0.9 || shape.on_lattice_axes < 0.1);
            // The jump less the free contraction between the two sides: the opening, within
            // the direction error of the digital line's principal axis (cos of a few degrees).
            assert!((shape.width_mean_m / 20e-6 - 1.0).abs() < 0.01, "{}", shape.width_mean_m);
            assert!((shape.width_max_m / 20e-6 - 1.0).abs() < 0.01, "{}", shape.width_max_m);
            assert_eq!(shape.surface_cracks, 0);
        }
    }

    /// The direction measure on cracks whose directions are spread evenly: straight cracks of
    /// 6 to 24 mm at 36 angles over 180°, digitised on lattices of 1, 0.5 and 0.25 mm, put the
    /// length read on the lattice's axes within 4 points of the share an even spread gives
    /// (22.2 %); a 6 mm crack gives no direction (it cannot span the 8 mm neighbourhood).
    #[test]
    fn evenly_spread_directions_read_as_even() {
        for (dx, half) in [(0.5e-3, 3e-3), (0.5e-3, 6e-3), (1e-3, 6e-3), (1e-3, 12e-3), (0.25e-3, 6e-3)] {
            let short = half < 3.5e-3;
            let dx_label = format!("dx {dx}, length {}", 2.0 * half);
            let mut hist = vec![0.0; (180.0 / BIN_DEG) as usize];
            for k in 0..36 {
                let deg = 2.5 + 5.0 * k as f64;
                let shape = straight_crack(dx, 0.0, deg, [0.0, 0.0], half, 0.0, 0.0);
                for (h, w) in hist.iter_mut().zip(&shape.orientation_m) {
                    *h += w;
                }
            }
            let total: f64 = hist.iter().sum();
            let on_axes = (hist[0] + hist[8] + hist[9] + hist[17]) / total.max(1e-30);
            println!(
                "{dx_label}: {:.1} mm read, on the axes {:.3}; {:?}",
                total * 1e3,
                on_axes,
                hist.iter().map(|h| (h / total * 100.0).round()).collect::<Vec<_>>()
            );
            if short {
                assert_eq!(total, 0.0, "{dx_label}: a short crack read");
            } else {
                assert!((on_axes - 2.0 / 9.0).abs() < 0.04, "{dx_label}: {on_axes}");
            }
        }
    }

    #[test]
    fn a_crack_from_the_surface_along_the_radius_runs_radially() {
        let deg = 25.0f64;
        let dir = [deg.to_radians().cos(), deg.to_radians().sin()];
        let middle = 0.5 * (R + 10e-3);
        let radial = straight_crack(DX, 0.0, deg, [middle * dir[0], middle * dir[1]], 0.5 * (R - 10e-3), 10e-6, 0.0);
        assert_eq!((radial.surface_cracks, radial.radial_surface_cracks), (1, 1));
        // It meets the circle r = 10 mm (where the helper counts crossings) once, at its inner end.
        assert_eq!(radial.crossing_cracks, Some(1));
        // Along the surface's tangent, a chord 8 mm long whose middle lies 0.3 mm inside.
        let tangent =
            straight_crack(DX, 0.0, deg + 90.0, [(R - 0.3e-3) * dir[0], (R - 0.3e-3) * dir[1]], 4e-3, 10e-6, 0.0);
        assert_eq!((tangent.surface_cracks, tangent.radial_surface_cracks), (1, 0));
    }

    #[test]
    fn principal_axes_of_lines() {
        let line = |deg: f64| -> Vec<[f64; 2]> {
            let a = deg.to_radians();
            (0..9).map(|k| [k as f64 * a.cos(), k as f64 * a.sin()]).collect()
        };
        for deg in [0.0, 30.0, 45.0, 90.0, 135.0, 170.0] {
            let (angle, elongation) = principal_axis(&line(deg)).unwrap();
            assert!((angle.to_degrees() - deg).abs() < 1e-9, "{deg}: {}", angle.to_degrees());
            assert!((elongation - 1.0).abs() < 1e-12);
        }
        assert!(principal_axis(&[[0.0, 0.0]]).is_none());
    }
}
