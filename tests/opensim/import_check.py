#!/usr/bin/env python3
"""OpenSim's own model against the problem `colloc import` made from it.

Usage:
    python import_check.py --osim MODEL.osim --problem PROBLEM.json --solution DIR [--poses N]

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

Prints the largest differences and exits 1 if a check fails.
"""

import argparse
import json
import sys

import opensim as osim

LENGTH_TOL = 1e-6  # m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--osim", required=True)
    ap.add_argument("--problem", required=True)
    ap.add_argument("--solution", required=True)
    ap.add_argument("--poses", type=int, default=50)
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

    for i in poses:
        for j in joints:
            coords[j].setValue(state, sol["angles"][j][i], False)
        model.realizePosition(state)
        for m in muscles:
            mus = model.getMuscles().get(m)
            note("length", abs(mus.getLength(state) - sol["muscles"][m]["length"][i]), (i, m))
            arms = sol["muscles"][m]["moment_arm"]
            for j in joints:
                got = mus.computeMomentArm(state, coords[j])
                want = arms[j][i] if j in arms else 0.0
                note("moment_arm", abs(got - want), (i, m, j))
    ok = True
    print(f"poses: {len(poses)} of {n} nodes, joints: {', '.join(joints)}, muscles: {len(muscles)}")
    for key in ("length", "moment_arm"):
        d, where = worst[key]
        print(f"largest |{key} difference|: {d:.3e} m (node, muscle[, joint] {where})")
        if d > LENGTH_TOL:
            print(f"FAIL: {key} differs by {d:.3e} m > {LENGTH_TOL} m at {where}")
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


if __name__ == "__main__":
    main()
