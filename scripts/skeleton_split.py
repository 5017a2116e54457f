#!/usr/bin/env python3
"""Where a D1 run's crack skeleton lies: at the ITZ, in the mortar near the drying surface, or in
the mortar inside (docs/model.md §7.12).

    python3 scripts/skeleton_split.py [--min-opening-um=W] EXPORT.csv DX_MM [EXPORT.csv DX_MM ...]

Each EXPORT.csv is a final step written by `workbench ... --export DIR` (lattice angle 0). The
damaged particles (damage > 0) are thinned by scikit-image's `thin`, Guo & Hall's (1989)
thinning A1 that src/solver/cracks.rs implements (its total is the summary's crack_length_mm
with the cracks under 1 mm added); by the Zhang & Suen (1984) thinning src/solver/cracks.rs used
before (re-implemented here); and by scikit-image's `skeletonize`. Each skeleton pixel carries
the length src/solver/cracks.rs gives it (half of each side link, half of each diagonal link no
side pair carries) and the phase of its particle (0 mortar, 1 ITZ).
Where a run is finer than BLOCK_MM (0.5 mm), its damaged set is also binned on square blocks of
that size (a block damaged where any, or half, of its particles are) and thinned there by
Guo & Hall: the skeleton drawn with a ruler in mm instead of the lattice's. With
--min-opening-um=W a crack is made of the particles open by W or more (the export's
crack_opening_um), as `cracks.min_opening_um` has it; the last columns are then the summary's
crack_length_mm, crack_count and dominant_cracks under that key.
"""
import sys

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from skimage.morphology import skeletonize, thin

# Ring neighbours P2 ... P9 clockwise from north, as Zhang & Suen number them (row, column).
RING = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]
SURFACE_BAND_MM = 2.0  # as crack_measures::SURFACE_BAND_M
BLOCK_MM = 0.5  # the seed's spacing
ADJACENCY_MM = 0.75  # cracks.adjacency_mm's default
MIN_LENGTH_MM = 1.0  # cracks.min_length_mm's default
DOMINANT_LENGTH_MM = 10.0  # cracks.dominant_length_mm's default


def ring(padded):
    h, w = padded.shape[0] - 2, padded.shape[1] - 2
    return [padded[1 + a : 1 + a + h, 1 + b : 1 + b + w] for a, b in RING]


def zhang_suen(image):
    on = np.pad(image.astype(bool), 1)
    while True:
        changed = False
        for sub_pass in (0, 1):
            p = ring(on)
            centre = on[1:-1, 1:-1]
            b = sum(x.astype(int) for x in p)
            a = sum(((~p[k]) & p[(k + 1) % 8]).astype(int) for k in range(8))
            p2, p4, p6, p8 = p[0], p[2], p[4], p[6]
            side = ~(p4 & p6 & (p2 | p8)) if sub_pass == 0 else ~(p2 & p8 & (p4 | p6))
            remove = centre & (b >= 2) & (b <= 6) & (a == 1) & side
            if remove.any():
                changed = True
                on = on.copy()
                on[1:-1, 1:-1] = centre & ~remove
        if not changed:
            return on[1:-1, 1:-1]


def pixel_lengths(skeleton, pitch):
    p = ring(np.pad(skeleton, 1))
    length = np.zeros(skeleton.shape)
    for k in range(8):
        if k % 2 == 0:
            length += (skeleton & p[k]) * 0.5 * pitch
        else:
            length += (skeleton & p[k] & ~p[k - 1] & ~p[(k + 1) % 8]) * 0.5 * np.sqrt(2) * pitch
    return length


def split(csv, dx, min_opening_um=0.0):
    d = pd.read_csv(csv)
    cracked = d.crack_opening_um.values >= min_opening_um if min_opening_um > 0 else d.damage.values > 0
    u = np.round(d.x_mm.values / dx).astype(int)
    v = np.round(d.y_mm.values / dx).astype(int)
    u -= u.min()
    v -= v.min()
    damaged = np.zeros((v.max() + 1, u.max() + 1), bool)
    damaged[v[cracked], u[cracked]] = True
    owner = -np.ones(damaged.shape, int)
    owner[v, u] = np.arange(len(d))
    radius = np.hypot(d.x_mm.values, d.y_mm.values).max() + 0.5 * dx
    # The cracks: damaged particles joined within the adjacency (never below 1.5 dx).
    hit = np.flatnonzero(cracked)
    pairs = cKDTree(np.c_[d.x_mm.values[hit], d.y_mm.values[hit]]).query_pairs(
        max(ADJACENCY_MM, 1.5 * dx) * (1 + 1e-9), output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(hit), len(hit)))
    crack_of = -np.ones(len(d), int)
    crack_of[hit] = connected_components(graph, directed=False)[1]
    rows = {}
    block = int(round(BLOCK_MM / dx))
    if block > 1:
        bu, bv = u // block, v // block
        hits = np.zeros((bv.max() + 1, bu.max() + 1))
        count = np.zeros_like(hits)
        np.add.at(hits, (bv, bu), cracked)
        np.add.at(count, (bv, bu), 1)
        for rule, image in (("any", hits > 0), ("half", hits >= 0.5 * np.maximum(count, 1))):
            total = pixel_lengths(thin(image), block * dx).sum()
            rows[f"guo_hall on {BLOCK_MM} mm blocks ({rule})"] = {"total": total}
    for name, skeleton in (
        ("guo_hall", thin(damaged)),
        ("zhang_suen", zhang_suen(damaged)),
        ("skeletonize", skeletonize(damaged)),
    ):
        length = pixel_lengths(skeleton, dx)
        y, x = np.nonzero(skeleton)
        part, ll = owner[y, x], length[y, x]
        phase = d.phase.values[part]
        near_surface = np.hypot(d.x_mm.values[part], d.y_mm.values[part]) > radius - SURFACE_BAND_MM
        per_crack = np.bincount(crack_of[part], weights=ll)
        rows[name] = {
            "total": ll.sum(),
            "counted": per_crack[per_crack >= MIN_LENGTH_MM * (1 - 1e-9)].sum(),
            "count": float((per_crack >= MIN_LENGTH_MM * (1 - 1e-9)).sum()),
            "dominant": float((per_crack >= DOMINANT_LENGTH_MM * (1 - 1e-9)).sum()),
            "itz": ll[phase == 1].sum(),
            "mortar_surface": ll[(phase == 0) & near_surface].sum(),
            "mortar_inside": ll[(phase == 0) & ~near_surface].sum(),
            "other": ll[(phase != 0) & (phase != 1)].sum(),
        }
    return rows


def main(args):
    min_opening_um = 0.0
    if args and args[0].startswith("--min-opening-um="):
        min_opening_um = float(args[0].split("=", 1)[1])
        args = args[1:]
    if len(args) < 2 or len(args) % 2:
        sys.exit(__doc__)
    print("run, thinning, total, ITZ, mortar within 2 mm of the surface, mortar inside, other, "
          "in cracks of at least 1 mm (the summary's crack_length_mm) (mm), "
          "crack_count, dominant_cracks")
    for csv, dx in zip(args[::2], args[1::2]):
        for name, r in split(csv, float(dx), min_opening_um).items():
            keys = ("itz", "mortar_surface", "mortar_inside", "other", "counted", "count", "dominant")
            parts = ", ".join("" if r.get(k) is None else f"{r[k]:.1f}" for k in keys)
            print(f"{csv}, {name}, {r['total']:.1f}, {parts}")


if __name__ == "__main__":
    main(sys.argv[1:])
