//! Cracks from failed particles (docs/model.md §7): connected sets of failed particles (neighbours
//! within 1.5·dx), each measured by its skeleton (the set thinned to curves one particle wide),
//! which does not count a thick crack twice and whose links are the crack centre lines the viewer
//! draws. A crack counts, is dominant, and is ranked by its skeleton's length; the minimum
//! spanning tree of its particle centres, about N_failed·dx, is kept beside it for comparison
//! with the seed's measure.

use super::geometry::ParticleSet;
use super::meso::Phase;
use super::neighbours::NeighbourList;

/// One crack.
#[derive(Clone, Debug, PartialEq)]
pub struct Crack {
    /// Its failed particles.
    pub particles: Vec<u32>,
    /// Minimum-spanning-tree edges (particle index pairs).
    pub segments: Vec<(u32, u32)>,
    /// Total MST length (m): a crack two particles thick counts about twice.
    pub spanning_tree_m: f64,
    /// Length of its skeleton (m): the crack's length.
    pub skeleton_m: f64,
    /// Its skeleton particles, each with the skeleton length it carries (m).
    pub skeleton: Vec<(u32, f64)>,
    /// The links of its skeleton (particle index pairs): the crack's centre line, as drawn.
    pub skeleton_links: Vec<(u32, u32)>,
    /// Contains a particle of the outermost layer (within one spacing of r = R).
    pub reaches_surface: bool,
    /// Its skeleton at least the counting length, and at least the dominant length.
    pub counted: bool,
    pub dominant: bool,
    /// Contains an ITZ particle or borders one.
    pub touches_itz: bool,
    /// Borders an aggregate particle (the ring's core included).
    pub touches_aggregate: bool,
}

/// Crack metrics of one state (docs/model.md §7).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrackAnalysis {
    /// All connected sets, longest skeleton first (including those shorter than the counting
    /// length).
    pub cracks: Vec<Crack>,
    /// Cracks whose skeleton is at least `min_length_m` long.
    pub count: usize,
    /// Total skeleton length of the counted cracks (m).
    pub total_length_m: f64,
    /// Total spanning-tree length of the counted cracks (m).
    pub total_spanning_tree_m: f64,
    /// Skeleton length of the longest crack (m).
    pub longest_m: f64,
    /// Cracks whose skeleton is at least `dominant_length_m` long.
    pub dominant: usize,
    /// Failed particles by phase (`Phase::ALL` order) and in total.
    pub failed_by_phase: [usize; 3],
    pub failed: usize,
}

struct DisjointSet {
    parent: Vec<u32>,
    rank: Vec<u8>,
}

impl DisjointSet {
    fn new(n: usize) -> Self {
        DisjointSet { parent: (0..n as u32).collect(), rank: vec![0; n] }
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        let (hi, lo) = if self.rank[ra as usize] >= self.rank[rb as usize] { (ra, rb) } else { (rb, ra) };
        self.parent[lo as usize] = hi;
        if self.rank[hi as usize] == self.rank[lo as usize] {
            self.rank[hi as usize] += 1;
        }
        true
    }
}

/// Finds the cracks among the failed real particles. `adjacency` lists neighbours within
/// 1.5·dx; a crack counts when its skeleton is at least `min_length_m` long, and is dominant
/// from `dominant_length_m`.
pub fn analyse(
    particles: &ParticleSet,
    adjacency: &NeighbourList,
    phases: &[Phase],
    failed: &[bool],
    min_length_m: f64,
    dominant_length_m: f64,
) -> CrackAnalysis {
    let n = failed.len();
    let mut analysis = CrackAnalysis::default();
    let failed_list: Vec<u32> = (0..n as u32).filter(|&i| failed[i as usize]).collect();
    for &i in &failed_list {
        analysis.failed_by_phase[phases[i as usize].index()] += 1;
    }
    analysis.failed = failed_list.len();
    if failed_list.is_empty() {
        return analysis;
    }
    // Kruskal over failed–failed edges: the MST forest is the union of each component's
    // MST, and since each component is connected within 1.5·dx its Euclidean MST uses only
    // such edges.
    let dist = |a: u32, b: u32| {
        let (a, b) = (a as usize, b as usize);
        ((particles.x[a] - particles.x[b]).powi(2) + (particles.y[a] - particles.y[b]).powi(2)).sqrt()
    };
    let mut edges: Vec<(f64, u32, u32)> = Vec::new();
    for &i in &failed_list {
        for &j in adjacency.of(i as usize) {
            if j > i && (j as usize) < n && failed[j as usize] {
                edges.push((dist(i, j), i, j));
            }
        }
    }
    edges.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut sets = DisjointSet::new(n);
    let mut tree: Vec<(f64, u32, u32)> = Vec::new();
    for (d, a, b) in edges {
        if sets.union(a, b) {
            tree.push((d, a, b));
        }
    }
    let mut index_of_root = std::collections::HashMap::new();
    let surface = particles.radius - particles.dx;
    for &i in &failed_list {
        let root = sets.find(i);
        let k = *index_of_root.entry(root).or_insert_with(|| {
            analysis.cracks.push(Crack {
                particles: Vec::new(),
                segments: Vec::new(),
                spanning_tree_m: 0.0,
                skeleton_m: 0.0,
                skeleton: Vec::new(),
                skeleton_links: Vec::new(),
                reaches_surface: false,
                counted: false,
                dominant: false,
                touches_itz: false,
                touches_aggregate: false,
            });
            analysis.cracks.len() - 1
        });
        let crack = &mut analysis.cracks[k];
        crack.particles.push(i);
        crack.reaches_surface |= particles.radius_of(i as usize) > surface;
        let borders =
            |phase: Phase| adjacency.of(i as usize).iter().any(|&j| (j as usize) < n && phases[j as usize] == phase);
        crack.touches_itz |= phases[i as usize] == Phase::Itz || borders(Phase::Itz);
        crack.touches_aggregate |= borders(Phase::Aggregate);
    }
    for (d, a, b) in tree {
        let k = index_of_root[&sets.find(a)];
        analysis.cracks[k].segments.push((a, b));
        analysis.cracks[k].spanning_tree_m += d;
    }
    let skeleton = skeleton_of(particles, &failed_list);
    for (i, length) in skeleton.points {
        let k = index_of_root[&sets.find(i)];
        analysis.cracks[k].skeleton_m += length;
        analysis.cracks[k].skeleton.push((i, length));
    }
    for (a, b) in skeleton.links {
        let k = index_of_root[&sets.find(a)];
        analysis.cracks[k].skeleton_links.push((a, b));
    }
    analysis.cracks.sort_by(|a, b| {
        b.skeleton_m
            .total_cmp(&a.skeleton_m)
            .then(b.spanning_tree_m.total_cmp(&a.spanning_tree_m))
            .then(a.particles[0].cmp(&b.particles[0]))
    });
    for c in &mut analysis.cracks {
        c.counted = c.skeleton_m >= min_length_m * (1.0 - 1e-9);
        c.dominant = c.skeleton_m >= dominant_length_m * (1.0 - 1e-9);
        if c.counted {
            analysis.count += 1;
            analysis.total_length_m += c.skeleton_m;
            analysis.total_spanning_tree_m += c.spanning_tree_m;
        }
        analysis.dominant += c.dominant as usize;
    }
    analysis.longest_m = analysis.cracks.first().map_or(0.0, |c| c.skeleton_m);
    analysis
}

/// The skeleton of the failed particles on their lattice (Guo & Hall's 1989 two-sub-pass
/// thinning A1, which keeps the set's connectivity and its end points, and thins a staircase,
/// a crack that runs diagonally through side neighbours, to its diagonal where Zhang & Suen's
/// 1984 thinning ate it from its ends), and the length each skeleton particle
/// contributes: half of each link to a skeleton neighbour, dx across a side, √2 dx across a
/// corner unless the two side neighbours between them carry the link already.
fn skeleton_of(particles: &ParticleSet, failed: &[u32]) -> Skeleton {
    let dx = particles.dx;
    // Cells on the lattice, in its own axes.
    let at = |i: u32| {
        let [u, v] = particles.lattice_coords(i as usize);
        (u.round() as i64, v.round() as i64)
    };
    let (x0, y0) = failed.iter().fold((i64::MAX, i64::MAX), |(x, y), &i| (x.min(at(i).0), y.min(at(i).1)));
    let cell = |i: u32| ((at(i).0 - x0) as usize + 1, (at(i).1 - y0) as usize + 1);
    let (mut w, mut h) = (0, 0);
    for &i in failed {
        let (cx, cy) = cell(i);
        (w, h) = (w.max(cx + 2), h.max(cy + 2));
    }
    let mut on = vec![false; w * h];
    let mut owner = vec![u32::MAX; w * h];
    for &i in failed {
        let (cx, cy) = cell(i);
        on[cy * w + cx] = true;
        owner[cy * w + cx] = i;
    }
    // Neighbours clockwise from north.
    let ring = |on: &[bool], c: usize| -> [bool; 8] {
        [c - w, c - w + 1, c + 1, c + w + 1, c + w, c + w - 1, c - 1, c - w - 1].map(|k| on[k])
    };
    loop {
        let mut changed = false;
        for pass in 0..2 {
            let remove: Vec<usize> = (0..w * h)
                .filter(|&c| on[c])
                .filter(|&c| {
                    // Guo & Hall's x1 … x8 anticlockwise from east.
                    let p = ring(&on, c);
                    let x = [p[2], p[1], p[0], p[7], p[6], p[5], p[4], p[3]];
                    let at = |k: usize| x[(k - 1) % 8];
                    // C(P): the 8-connected runs of set neighbours; N(P): the smaller of the two
                    // counts of set pairs, which keeps a line's end and a staircase's.
                    let runs = (1..=4).filter(|&i| !at(2 * i - 1) && (at(2 * i) || at(2 * i + 1))).count();
                    let n1 = (1..=4).filter(|&k| at(2 * k - 1) || at(2 * k)).count();
                    let n2 = (1..=4).filter(|&k| at(2 * k) || at(2 * k + 1)).count();
                    // (x2 ∨ x3 ∨ ¬x8) ∧ x1 = 0 in the first sub-pass, (x6 ∨ x7 ∨ ¬x4) ∧ x5 = 0
                    // in the second.
                    let side = if pass == 0 {
                        !((at(2) || at(3) || !at(8)) && at(1))
                    } else {
                        !((at(6) || at(7) || !at(4)) && at(5))
                    };
                    runs == 1 && (2..=3).contains(&n1.min(n2)) && side
                })
                .collect();
            changed |= !remove.is_empty();
            for c in remove {
                on[c] = false;
            }
        }
        if !changed {
            break;
        }
    }
    let diagonal = std::f64::consts::SQRT_2 * dx;
    // Offsets of the ring's neighbours in cells, to name the linked neighbour.
    let step = [-(w as isize), -(w as isize) + 1, 1, w as isize + 1, w as isize, w as isize - 1, -1, -(w as isize) - 1];
    let mut skeleton = Skeleton::default();
    for c in (0..w * h).filter(|&c| on[c]) {
        let p = ring(&on, c);
        let mut length = 0.0;
        for k in 0..8 {
            if !p[k] {
                continue;
            }
            let linked = if k % 2 == 0 {
                length += 0.5 * dx;
                true
            } else if !p[k - 1] && !p[(k + 1) % 8] {
                length += 0.5 * diagonal;
                true
            } else {
                false
            };
            let other = (c as isize + step[k]) as usize;
            if linked && other > c {
                skeleton.links.push((owner[c], owner[other]));
            }
        }
        skeleton.points.push((owner[c], length));
    }
    skeleton
}

/// A skeleton on the lattice: its particles with the length each contributes, and the links
/// between neighbouring skeleton particles that carry that length.
#[derive(Default)]
struct Skeleton {
    points: Vec<(u32, f64)>,
    links: Vec<(u32, u32)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::meso::{assign_phases, InclusionSurface, MesoStructure};

    /// A 40 mm mortar disk at spacing `dx` with its crack adjacency and phases.
    fn mortar_disk(dx: f64) -> (ParticleSet, NeighbourList, Vec<Phase>) {
        let p = ParticleSet::lattice_disk(20e-3, dx, 0.0);
        let adjacency = NeighbourList::build(&p.x, &p.y, 1.5 * dx);
        let none = MesoStructure { aggregates: vec![], area_fraction: 0.0, attempts: 0 };
        let phases = assign_phases(&p, &none, dx, InclusionSurface::Staircase).phases;
        (p, adjacency, phases)
    }

    #[test]
    fn a_line_and_a_pair_of_failed_particles() {
        let dx = 1e-3;
        let (p, adjacency, phases) = mortar_disk(dx);
        let mut failed = vec![false; p.n_real];
        let at =
            |x: f64, y: f64| (0..p.n_real).find(|&i| (p.x[i] - x).abs() < 1e-9 && (p.y[i] - y).abs() < 1e-9).unwrap();
        // A radial line of 11 particles from the surface inwards: 10 mm long.
        for k in 0..11 {
            failed[at(20e-3 - k as f64 * dx, 0.0)] = true;
        }
        // A diagonal pair somewhere else: √2 mm, below the 2·dx counting length.
        failed[at(-5e-3, -5e-3)] = true;
        failed[at(-4e-3, -4e-3)] = true;
        let a = analyse(&p, &adjacency, &phases, &failed, 2.0 * dx, 10e-3);
        assert_eq!(a.cracks.len(), 2);
        assert_eq!(a.count, 1);
        assert_eq!(a.dominant, 1);
        assert!((a.longest_m - 10e-3).abs() < 1e-12);
        assert!((a.total_length_m - 10e-3).abs() < 1e-12);
        assert!(a.cracks[0].reaches_surface && !a.cracks[1].reaches_surface);
        assert_eq!(a.cracks[0].segments.len(), 10);
        assert!((a.cracks[1].spanning_tree_m - 2f64.sqrt() * dx).abs() < 1e-12);
        assert_eq!(a.failed, 13);
        assert_eq!(a.failed_by_phase, [13, 0, 0]);
        // A line one particle wide is its own skeleton.
        assert!((a.cracks[0].skeleton_m - 10e-3).abs() < 1e-12, "{}", a.cracks[0].skeleton_m);
        assert!((a.cracks[1].skeleton_m - 2f64.sqrt() * dx).abs() < 1e-12);
    }

    /// Two parallel bands 0.5 mm apart are one crack zone: at dx = 0.25 mm the 0.75 mm
    /// adjacency joins them as the lattice's diagonal neighbours do at 0.5 mm, where at 0.25 mm
    /// the lattice's neighbours alone (0.375 mm) would count two cracks; bands 1 mm apart stay
    /// two cracks at both spacings.
    #[test]
    fn the_crack_adjacency_is_a_length_not_a_lattice_relation() {
        let adjacency_m: f64 = 0.75e-3;
        for (dx, gap, zones) in [(0.25e-3, 0.5e-3, 1), (0.5e-3, 0.5e-3, 1), (0.25e-3, 1e-3, 2), (0.5e-3, 1e-3, 2)] {
            let p = ParticleSet::lattice_disk(20e-3, dx, 0.0);
            let none = MesoStructure { aggregates: vec![], area_fraction: 0.0, attempts: 0 };
            let phases = assign_phases(&p, &none, dx, InclusionSurface::Staircase).phases;
            let failed: Vec<bool> = (0..p.n_real)
                .map(|i| p.x[i].abs() <= 5e-3 + 1e-9 && [0.0, gap].iter().any(|&y| (p.y[i] - y).abs() < 1e-9))
                .collect();
            let count = |radius: f64| {
                let adjacency = NeighbourList::build(&p.x, &p.y, radius * (1.0 + 1e-9));
                analyse(&p, &adjacency, &phases, &failed, 1e-3, 10e-3).count
            };
            assert_eq!(count(adjacency_m.max(1.5 * dx)), zones, "dx {dx}, gap {gap}");
            if dx < 0.5e-3 && gap < 1e-3 {
                assert_eq!(count(1.5 * dx), 2, "the lattice's neighbours split the zone at dx {dx}");
            }
        }
    }

    /// A crack three particles thick is counted three times by the spanning tree and once by
    /// its skeleton, which ends about half the thickness short of each end (a medial axis) or,
    /// on a diagonal band, with a step of one spacing at each end (Guo & Hall's thinning keeps
    /// a staircase's end).
    #[test]
    fn the_skeleton_counts_a_thick_crack_once() {
        let dx = 1e-3;
        let (p, adjacency, phases) = mortar_disk(dx);
        let grid = |i: usize| ((p.x[i] / dx).round() as i64, (p.y[i] / dx).round() as i64);
        for (name, inside, length) in [
            (
                "horizontal",
                Box::new(|x: i64, y: i64| (-10..=10).contains(&x) && y.abs() <= 1) as Box<dyn Fn(i64, i64) -> bool>,
                20e-3,
            ),
            (
                "diagonal",
                Box::new(|x: i64, y: i64| (-7..=7).contains(&x) && (y - x).abs() <= 1),
                14.0 * 2f64.sqrt() * 1e-3,
            ),
        ] {
            let failed: Vec<bool> = (0..p.n_real).map(|i| inside(grid(i).0, grid(i).1)).collect();
            let a = analyse(&p, &adjacency, &phases, &failed, 2.0 * dx, 10e-3);
            assert_eq!(a.cracks.len(), 1);
            let (mst, skeleton) = (a.cracks[0].spanning_tree_m, a.cracks[0].skeleton_m);
            println!(
                "{name}: spanning tree {:.1} mm, skeleton {:.2} mm, length {:.2} mm",
                mst * 1e3,
                skeleton * 1e3,
                length * 1e3
            );
            assert!(mst > 2.0 * length, "{name}: {mst}");
            assert!(
                skeleton <= length + 2.0 * dx + 1e-12 && skeleton >= length - 3.0 * 2f64.sqrt() * dx,
                "{name}: skeleton {skeleton}"
            );
        }
    }

    /// A crack is counted, ranked and called dominant by its skeleton: a band three particles
    /// thick and 8 mm long has 26 mm of spanning tree (dominant by the seed's measure) but is
    /// an 8 mm crack, not dominant; a line 12 mm long beside it is the longest and dominant;
    /// and a blob 2 × 2 thins to less than the counting length.
    #[test]
    fn cracks_are_counted_by_their_skeleton() {
        let dx = 1e-3;
        let (p, adjacency, phases) = mortar_disk(dx);
        let grid = |i: usize| ((p.x[i] / dx).round() as i64, (p.y[i] / dx).round() as i64);
        let failed: Vec<bool> = (0..p.n_real)
            .map(|i| {
                let (x, y) = grid(i);
                let band = (-4..=4).contains(&x) && (6..=8).contains(&y);
                let line = (-6..=6).contains(&x) && y == -6;
                let blob = (10..=11).contains(&x) && (0..=1).contains(&y);
                band || line || blob
            })
            .collect();
        let a = analyse(&p, &adjacency, &phases, &failed, 2.0 * dx, 10e-3);
        assert_eq!(a.cracks.len(), 3);
        let (line, band, blob) = (&a.cracks[0], &a.cracks[1], &a.cracks[2]);
        assert_eq!((line.particles.len(), band.particles.len(), blob.particles.len()), (13, 27, 4));
        assert!((line.skeleton_m - 12e-3).abs() < 1e-12 && line.dominant);
        assert!((band.spanning_tree_m - 26e-3).abs() < 1e-12, "{}", band.spanning_tree_m);
        assert!(band.skeleton_m <= 8e-3 + 1e-12 && band.counted && !band.dominant, "{}", band.skeleton_m);
        assert!(blob.skeleton_m < 2.0 * dx && !blob.counted, "{}", blob.skeleton_m);
        assert_eq!((a.count, a.dominant), (2, 1));
        assert!((a.total_length_m - line.skeleton_m - band.skeleton_m).abs() < 1e-12);
        assert!((a.total_spanning_tree_m - 12e-3 - 26e-3).abs() < 1e-12);
        assert!((a.longest_m - 12e-3).abs() < 1e-12);
    }

    /// A crack that runs diagonally through side neighbours (a staircase two particles thick
    /// along the diagonal) is a crack as long as its diagonal: the thinning takes it down to
    /// the diagonal and keeps its ends (Zhang & Suen's thinning ate it from its ends to 1 mm).
    #[test]
    fn a_staircase_crack_is_as_long_as_its_diagonal() {
        let dx = 1e-3;
        let (p, adjacency, phases) = mortar_disk(dx);
        let grid = |i: usize| ((p.x[i] / dx).round() as i64, (p.y[i] / dx).round() as i64);
        for (name, inside) in [
            (
                "rising",
                Box::new(|x: i64, y: i64| (-10..=9).contains(&y) && (x == y || x == y + 1))
                    as Box<dyn Fn(i64, i64) -> bool>,
            ),
            ("falling", Box::new(|x: i64, y: i64| (-10..=9).contains(&y) && (x == -y || x == -y + 1))),
        ] {
            let failed: Vec<bool> = (0..p.n_real).map(|i| inside(grid(i).0, grid(i).1)).collect();
            let a = analyse(&p, &adjacency, &phases, &failed, 2.0 * dx, 10e-3);
            assert_eq!(a.cracks.len(), 1, "{name}");
            // Twenty steps: nineteen diagonals and the step at one end.
            let diagonal = 19.0 * 2f64.sqrt() * dx;
            let skeleton = a.cracks[0].skeleton_m;
            println!("{name}: skeleton {:.2} mm, diagonal {:.2} mm", skeleton * 1e3, diagonal * 1e3);
            assert!(skeleton >= diagonal - 1e-12 && skeleton <= diagonal + dx + 1e-12, "{name}: {skeleton}");
            assert!(a.cracks[0].dominant);
        }
    }
}
