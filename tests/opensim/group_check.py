#!/usr/bin/env python3
"""OpenSim's own model against the muscle groups `colloc import --muscles
GROUP=A+B+...` made from it.

Usage:
    python group_check.py --osim MODEL.osim --problem PROBLEM.json

For each group (the problem's notes `--muscles GROUP=A+B: ...`), from the
original OpenSim model (OpenSim 4.6's API, not colloc's reader):

- its max_isometric_force_N is the members' sum, its optimal_ce_length_m
  the force-weighted mean optimal fibre length times the cosine of the
  force-weighted mean pennation (to 1e-12);
- at the problem's reference samples inside the window (the motion's own
  samples; every coordinate but the problem's joints at its default, as
  colloc holds them), the members' lengths and moment arms (`getLength`,
  `computeMomentArm`) give the force-weighted mean L and r; the group's
  path is its strongest member's: the mean of (its length - mean L) added
  to the members' force-weighted mean tendon slack length must be the
  group's tendon_slack_length_m (to 1e-6 m), and the largest differences
  the note reports (remaining length, moment arm per joint) must be
  OpenSim's to 0.01 mm.

Prints each group's numbers and exits 1 if a check fails.
"""

import argparse
import json
import math
import re
import sys

import opensim as osim


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--osim", required=True)
    ap.add_argument("--problem", required=True)
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    problem = json.load(open(a.problem))
    model = osim.Model(a.osim)
    state = model.initSystem()
    joints = [j["name"] for j in problem["joints"]]
    coords = {j: model.getJointSet().get(j).get_coordinates(0) for j in joints}
    ref = problem["reference"]
    tf = problem["grid"]["tf_s"]
    rows = [i for i, t in enumerate(ref["time_s"]) if 0.0 <= t <= tf]
    groups = []
    for n in problem["notes"]:
        m = re.match(r"--muscles (\S+?)=(\S+?): ", n)
        if m:
            groups.append((m.group(1), m.group(2).split("+"), n))
    if not groups:
        print("FAIL: no group in the problem's notes")
        sys.exit(1)
    spec = {m["name"]: m for m in problem["muscles"]}
    ok = True
    print(f"{len(groups)} groups, {len(rows)} reference samples in the window")
    for name, members, note in groups:
        mus = [model.getMuscles().get(m) for m in members]
        p = [m.getMaxIsometricForce() for m in mus]
        total = sum(p)
        w = [v / total for v in p]
        rep = max(range(len(p)), key=lambda k: (p[k], -k))
        lofl = sum(wi * m.getOptimalFiberLength() for wi, m in zip(w, mus))
        pen = sum(wi * m.getPennationAngleAtOptimalFiberLength() for wi, m in zip(w, mus))
        lsr = sum(wi * m.getTendonSlackLength() for wi, m in zip(w, mus))
        g = spec[name]
        checks = [
            ("max_isometric_force_N", g["max_isometric_force_N"], total, 1e-9),
            ("optimal_ce_length_m", g["optimal_ce_length_m"], lofl * math.cos(pen), 1e-12),
        ]
        diff, dr = [], [0.0] * len(joints)
        for i in rows:
            for j in joints:
                coords[j].setValue(state, math.radians(ref["angles_deg"][j][i]), False)
            model.realizePosition(state)
            lengths = [m.getLength(state) for m in mus]
            diff.append(lengths[rep] - sum(wi * l for wi, l in zip(w, lengths)))
            for k, j in enumerate(joints):
                r = [m.computeMomentArm(state, coords[j]) for m in mus]
                dr[k] = max(dr[k], abs(r[rep] - sum(wi * v for wi, v in zip(w, r))))
        offset = sum(diff) / len(diff)
        dl = max(abs(d - offset) for d in diff)
        checks.append(("tendon_slack_length_m", g["tendon_slack_length_m"], lsr + offset, 1e-6))
        reported = re.search(r"by at most ([0-9.]+) mm \(at most", note)
        arms = re.findall(r"([0-9.]+) mm \((\w+)\)", note.split("moment arms")[1])
        checks.append(("the note's remaining length difference, mm", float(reported.group(1)), dl * 1e3, 0.01))
        for (v, j) in arms:
            checks.append((f"the note's moment-arm difference at {j}, mm", float(v),
                           dr[joints.index(j)] * 1e3, 0.01))
        print(f"  {name} = {' + '.join(members)} (path {members[rep]}): length offset {offset * 1e3:.3f} mm, "
              f"remaining {dl * 1e3:.3f} mm, moment arms " +
              ", ".join(f"{d * 1e3:.3f} mm ({j})" for d, j in zip(dr, joints)))
        for what, got, want, tol in checks:
            if not abs(got - want) <= tol:
                print(f"FAIL: {name}: {what} is {got}, OpenSim gives {want} (tolerance {tol})")
                ok = False
    for j in joints:
        coords[j].setValue(state, coords[j].getDefaultValue(), False)
    print("all groups agree with OpenSim" if ok else "some groups differ from OpenSim")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
