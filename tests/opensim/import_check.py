#!/usr/bin/env python3
"""OpenSim's own model against the problem `colloc import` made from it.

Usage:
    python import_check.py --osim MODEL.osim --problem PROBLEM.json --solution DIR [--poses N] [--tol M]

DIR is a colloc output directory of a solution of PROBLEM (solution.json).
At N poses (default 50) spread over the solution's nodes, the original
OpenSim model is set to the solution's joint angles (each colloc joint is
the OpenSim joint of that name, its first coordinate; every other
coordinate at its default value) and checks:

- each imported muscle's muscle-tendon length (`getLength`) equals colloc's
  (solution.json `muscles.<m>.length`) to 1e-6 m;
- its moment arm about each imported joint (`computeMomentArm`, -dL/dq as
  colloc's) equals colloc's (0 where colloc's path does not cross) to 1e-6 m;
- the problem's segment masses add up to the model's bodies on the leg
  (sum to 1e-9 kg).

`--tol M` replaces the 1e-6 m of the first two (1e-9 m for a model whose
paths are FunctionBasedPaths: colloc's length is the same polynomial).

Prints the largest differences and exits 1 if a check fails.

A planarised model (`colloc import --hold zero --oblique-as-z`) is not
exact everywhere. Then:

- `--motion IK.mot` also sets every other coordinate of the model that the
  motion has (hip adduction and rotation, subtalar, mtp, ...) to the
  trial's value at the pose's time ("trial" poses; the window's start is
  the problem's first note, snapped to the motion's samples), beside the
  "held" poses where they stay at their defaults (0);
- the largest |length difference| and |moment arm difference| over the
  poses (and joints) are printed muscle by muscle for both;
- with `--hold motion` the "held" poses set the held coordinates to the
  values the problem's notes give (to the 6 decimals written there);
- `--expect FILE` (JSON: {"held"|"trial": {muscle: {"length_m", "moment_arm_m"}}})
  replaces the 1e-6 m tolerance muscle by muscle: an expected value up to
  1e-6 m must be met within 1e-6 m (exact), a larger one within 10 %, so
  the documented errors stay the measured ones; `--write-expect FILE`
  writes the measured values (two significant digits) in that form.
"""

import argparse
import bisect
import json
import math
import re
import sys

import opensim as osim

LENGTH_TOL = 1e-6  # m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--osim", required=True)
    ap.add_argument("--problem", required=True)
    ap.add_argument("--solution", required=True)
    ap.add_argument("--poses", type=int, default=50)
    ap.add_argument("--motion")
    ap.add_argument("--expect")
    ap.add_argument("--write-expect")
    ap.add_argument("--tol", type=float, default=LENGTH_TOL,
                    help="the length and moment-arm tolerance, m (1e-9 for polynomial paths)")
    a = ap.parse_args()
    # OpenSim logs to opensim.log in the working directory too: not here.
    osim.Logger.removeFileSink()
    problem = json.load(open(a.problem))
    sol = json.load(open(f"{a.solution}/solution.json"))
    model = osim.Model(a.osim)
    state = model.initSystem()
    joints = [j["name"] for j in problem["joints"]]
    coords = {j: model.getJointSet().get(j).get_coordinates(0) for j in joints}
    muscles = [m["name"] for m in problem["muscles"]]
    n = len(sol["time"])
    poses = sorted({round(k * (n - 1) / max(a.poses - 1, 1)) for k in range(a.poses)})
    worst = {"length": (0.0, None), "moment_arm": (0.0, None)}

    def note(key, d, where):
        if d > worst[key][0]:
            worst[key] = (d, where)

    own = {coords[j].getName() for j in joints}
    # `--hold motion` holds some coordinates at a value its notes give.
    held = {}
    for text in problem["notes"]:
        m = re.search(r": (\w+) held at (-?[0-9.]+) rad \([0-9.-]+ deg; --hold motion", text)
        if m:
            held[m.group(1)] = float(m.group(2))
    pose_sets = {"held": {i: held for i in poses} if held else None}
    if a.motion:
        pose_sets["trial"] = trial_values(a.motion, problem, sol, poses, model, own)
    per = {k: {m: {"length_m": 0.0, "moment_arm_m": 0.0} for m in muscles} for k in pose_sets}
    for kind, values in pose_sets.items():
        for i in poses:
            if values:
                for c, v in values[i].items():
                    model.getCoordinateSet().get(c).setValue(state, v, False)
            for j in joints:
                coords[j].setValue(state, sol["angles"][j][i], False)
            model.realizePosition(state)
            for m in muscles:
                mus = model.getMuscles().get(m)
                d = abs(mus.getLength(state) - sol["muscles"][m]["length"][i])
                per[kind][m]["length_m"] = max(per[kind][m]["length_m"], d)
                if kind == "held":
                    note("length", d, (i, m))
                arms = sol["muscles"][m]["moment_arm"]
                for j in joints:
                    got = mus.computeMomentArm(state, coords[j])
                    want = arms[j][i] if j in arms else 0.0
                    per[kind][m]["moment_arm_m"] = max(per[kind][m]["moment_arm_m"], abs(got - want))
                    if kind == "held":
                        note("moment_arm", abs(got - want), (i, m, j))
        if values:
            for c in values[poses[0]]:
                cs = model.getCoordinateSet().get(c)
                cs.setValue(state, cs.getDefaultValue(), False)
    ok = True
    print(f"poses: {len(poses)} of {n} nodes, joints: {', '.join(joints)}, muscles: {len(muscles)}")
    print("largest |difference| over the poses, m: " + ", ".join(
        f"{k} length, {k} moment arm" for k in pose_sets))
    for m in muscles:
        print(f"  {m:14s} " + " ".join(
            f"{per[k][m]['length_m']:.2e} {per[k][m]['moment_arm_m']:.2e}" for k in pose_sets))
    if a.write_expect:
        sig2 = lambda x: float(f"{x:.2g}")
        json.dump({k: {m: {q: sig2(v) for q, v in per[k][m].items()} for m in muscles} for k in per},
                  open(a.write_expect, "w"), indent=1)
    if a.expect:
        expect = json.load(open(a.expect))
        for k in pose_sets:
            for m in muscles:
                for q in ("length_m", "moment_arm_m"):
                    want = expect[k][m][q]
                    got = per[k][m][q]
                    good = got <= LENGTH_TOL if want <= LENGTH_TOL else abs(got - want) <= 0.1 * want
                    if not good:
                        print(f"FAIL: {k} poses, {m}: {q} differs by {got:.3e} m, documented {want:.2e} m")
                        ok = False
        print(f"per-muscle errors checked against {a.expect}")
    else:
        for key in ("length", "moment_arm"):
            d, where = worst[key]
            print(f"largest |{key} difference|: {d:.3e} m (node, muscle[, joint] {where})")
            if d > a.tol:
                print(f"FAIL: {key} differs by {d:.3e} m > {a.tol} m at {where}")
                ok = False
    # Masses: the leg's bodies (each segment's source names them).
    seg_mass = sum(s["mass_kg"] for s in problem["linkage"]["segments"])
    names = []
    for s in problem["linkage"]["segments"]:
        src = s["source"].split(": ", 1)[1].split(" (mass")[0]
        names += [p.strip().split("/")[-1] for p in src.split(" + ")]
    body_mass = sum(model.getBodySet().get(b).getMass() for b in names)
    print(f"segment masses {seg_mass:.9f} kg, OpenSim bodies {', '.join(names)} {body_mass:.9f} kg")
    if abs(seg_mass - body_mass) > 1e-9:
        print("FAIL: the segments' masses differ from the bodies'")
        ok = False
    sys.exit(0 if ok else 1)


def trial_values(path, problem, sol, poses, model, own):
    """Per pose: the motion's value (linear in time) of every model
    coordinate it has but colloc's joints, in the model's units."""
    lines = open(path).read().splitlines()
    end = next(k for k, l in enumerate(lines) if l.strip().lower() == "endheader")
    degrees = any(l.replace(" ", "").lower() == "indegrees=yes" for l in lines[:end])
    cols = lines[end + 1].split()
    rows = [[float(x) for x in l.split()] for l in lines[end + 2:] if l.strip()]
    time = [r[0] for r in rows]
    # The window's start: the first note says it to 0.1 ms; the reference's
    # first time is a motion sample minus it, exactly.
    t0_note = float(re.search(r"t = 0 at ([0-9.]+) s", problem["notes"][0]).group(1))
    tr0 = problem["reference"]["time_s"][0]
    t0 = min((t - tr0 for t in time), key=lambda c: abs(c - t0_note))
    cs = model.getCoordinateSet()
    names = [c for c in cols[1:] if cs.contains(c) and c not in own]
    out = {}
    for i in poses:
        t = t0 + sol["time"][i]
        k = min(max(bisect.bisect_right(time, t) - 1, 0), len(time) - 2)
        w = (t - time[k]) / (time[k + 1] - time[k])
        vals = {}
        for c in names:
            ci = cols.index(c)
            v = (1 - w) * rows[k][ci] + w * rows[k + 1][ci]
            rot = cs.get(c).getMotionType() == 1  # Rotational
            vals[c] = math.radians(v) if degrees and rot else v
        out[i] = vals
    return out


if __name__ == "__main__":
    main()
