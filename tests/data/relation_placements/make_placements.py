#!/usr/bin/env python3
"""Simulated tutors' relation lessons, written blind (only relations.tsv was read).

Each lesson is one line ``relation<TAB>x<TAB>y<TAB>z``: the TARGET object's measured
centre minus the LANDMARK object's measured centre, in millimetres, in the camera's
frame (x to the camera's right, y downwards, z away from the camera).

Model of one lesson
-------------------
* The tutor thinks in their own table frame: u = towards the tutor's right,
  v = away from the tutor.  "to the left of" is -u, "to the right of" +u,
  "in front of" -v (towards the speaker), "behind" +v; the actual direction is
  rotated off that axis by a small deviation, sometimes by a diagonal one.
  "near" / "close to" use any direction and a short distance.
* Convention: a tutor using the camera's view (or standing beside the camera)
  has x = u, z = v.  A tutor using their own view while facing the camera
  from across the table is mirrored: x = -u, z = -v.
* Objects have footprints and heights; the centre-to-centre distance is never
  less than what the two footprints plus a small gap need.  For "near" /
  "close to" the distance is the two footprints plus a small edge gap.
* The Kinect sees the front/top of each object, so its measured centre sits
  about 0.6 * half-depth nearer the camera than the true centre, and at half
  the object's height above the table (y negative is up).  Each measured centre
  gets Gaussian noise: sigma_xy per tutor (5-20 mm), depth sigma larger
  (factor 1.6-2.0, growing with the square of the distance from the camera).

Deterministic: fixed seeds, numpy's default_rng.  Run: python3 make_placements.py
"""

import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

RELATIONS = ["to the left of", "to the right of", "in front of", "behind",
             "near", "close to"]

# name: (width along table x, depth along table z, height) in mm
OBJECTS = {
    "mug": (80, 80, 95),
    "bottle": (70, 70, 220),
    "book": (150, 220, 30),
    "box": (120, 90, 60),
    "ball": (65, 65, 65),
    "apple": (75, 75, 75),
    "phone": (70, 140, 10),
    "can": (66, 66, 120),
    "remote": (50, 180, 25),
    "toy car": (100, 45, 40),
}

# (seed, convention, centre distance range for directional lessons (mm),
#  edge-to-edge gap range for near/close (mm), sigma_xy range (mm), depth noise factor,
#  deviation sigma (deg), probability of a diagonal placement,
#  counts per relation in RELATIONS order, switched lessons (1-based) or ())
TUTORS = {
    1: dict(seed=1101, convention="camera", where="stands beside the camera",
            dist=(80, 200), near_gap=(5, 40), sigma=(5, 9), zfac=1.6,
            dev=8.0, p_diag=0.10,
            counts=(12, 12, 11, 11, 7, 7), switched=()),
    2: dict(seed=2202, convention="own", where="sits across the table, facing the camera",
            dist=(140, 300), near_gap=(15, 60), sigma=(9, 14), zfac=1.8,
            dev=14.0, p_diag=0.25,
            counts=(13, 12, 12, 11, 6, 6), switched=()),
    3: dict(seed=3303, convention="camera", where="sits across the table, facing the camera, "
                                                  "but describes from the camera's view",
            dist=(30, 150), near_gap=(0, 25), sigma=(14, 20), zfac=2.0,
            dev=12.0, p_diag=0.20,
            counts=(12, 11, 12, 12, 7, 6), switched=None),  # chosen below
    4: dict(seed=4404, convention="own", where="stands across the table, facing the camera",
            dist=(50, 260), near_gap=(5, 50), sigma=(7, 12), zfac=1.7,
            dev=18.0, p_diag=0.35,
            counts=(11, 11, 11, 11, 7, 9), switched=()),
}

BASE_ANGLE = {  # direction in tutor frame (u, v), degrees from +u towards +v
    "to the right of": 0.0,
    "behind": 90.0,
    "to the left of": 180.0,
    "in front of": 270.0,
}


def half_extent(obj, ang, swapped):
    w, d, _ = OBJECTS[obj]
    if swapped:
        w, d = d, w
    return abs(np.cos(ang)) * w / 2 + abs(np.sin(ang)) * d / 2, d


def lesson(rng, t, rel, mirrored):
    names = list(OBJECTS)
    lm, tg = rng.choice(len(names), size=2, replace=False)
    lm, tg = names[lm], names[tg]
    sw_l, sw_t = rng.random() < 0.3, rng.random() < 0.3

    if rel in BASE_ANGLE:
        if rng.random() < t["p_diag"]:
            dev = rng.uniform(25, 45) * rng.choice([-1, 1])
        else:
            dev = float(np.clip(rng.normal(0, t["dev"]), -24, 24))
        ang = np.radians(BASE_ANGLE[rel] + dev)
        dist = rng.uniform(*t["dist"])
    else:
        ang = rng.uniform(0, 2 * np.pi)
        dist = None
    e_l, d_l = half_extent(lm, ang, sw_l)
    e_t, d_t = half_extent(tg, ang, sw_t)
    if dist is None:    # near / close to: a small gap between the two footprints
        dist = e_l + e_t + rng.uniform(*t["near_gap"])
    else:
        dist = max(dist, e_l + e_t + rng.uniform(5, 20))
    dist = min(max(dist, 30.0), 300.0)

    u, v = dist * np.cos(ang), dist * np.sin(ang)
    if (t["convention"] == "own") != mirrored:
        dx, dz = -u, -v
    else:
        dx, dz = u, v

    # true centres on the table, landmark somewhere on the table top
    xl, zl = rng.uniform(-200, 200), rng.uniform(750, 950)
    xt, zt = xl + dx, zl + dz
    h_l, h_t = OBJECTS[lm][2], OBJECTS[tg][2]
    table_y = 0.0
    # measured (visible-surface) centres
    ml = np.array([xl, table_y - h_l / 2, zl - 0.6 * d_l / 2])
    mt = np.array([xt, table_y - h_t / 2, zt - 0.6 * d_t / 2])
    s = rng.uniform(*t["sigma"])
    for m in (ml, mt):
        sz = s * t["zfac"] * (m[2] / 800.0) ** 2
        m += rng.normal(0, [s, s, sz])
    return mt - ml


def make_tutor(k):
    t = TUTORS[k]
    rng = np.random.default_rng(t["seed"])
    rels = [r for r, n in zip(RELATIONS, t["counts"]) for _ in range(n)]
    assert len(rels) == 60
    rng.shuffle(rels)
    switched = set()
    if t["switched"] is None:
        # tutor 3 slips into their own (mirrored) view twice: once for a run of
        # three directional lessons, later for one.
        directional = [i for i, r in enumerate(rels) if r in BASE_ANGLE]
        a = directional[16:19]      # a run of three directional lessons
        b = directional[38:39]      # a single one later on
        switched = {i + 1 for i in a + b}
        t["switched"] = tuple(sorted(switched))
    rows = []
    for i, rel in enumerate(rels):
        d = lesson(rng, t, rel, mirrored=(i + 1) in switched)
        rows.append((rel, d))
    return rows


def main():
    summary = {}
    for k in TUTORS:
        rows = make_tutor(k)
        path = os.path.join(HERE, "tutor_%d.tsv" % k)
        with open(path, "w") as f:
            f.write("relation\tx\ty\tz\n")
            for rel, d in rows:
                f.write("%s\t%.1f\t%.1f\t%.1f\n" % (rel, d[0], d[1], d[2]))
        counts = {r: sum(1 for rr, _ in rows if rr == r) for r in RELATIONS}
        summary[k] = (counts, TUTORS[k]["switched"], rows)
        print(path, counts, "switched:", TUTORS[k]["switched"])
    return summary


if __name__ == "__main__":
    main()
