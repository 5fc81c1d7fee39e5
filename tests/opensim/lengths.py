#!/usr/bin/env python3
"""Muscle-tendon lengths and moment arms from OpenSim at given poses.

Usage:
    python lengths.py --osim MODEL.osim --request REQUEST.json

REQUEST.json: {"coordinates": [names], "poses": [[values, rad]],
"muscles": [names]}. Every other coordinate stays at its default value.
Prints JSON: {"length": {muscle: [m per pose]}, "moment_arm": {muscle:
{coordinate: [m per pose]}}} (`getLength`, `computeMomentArm`).
"""

import argparse
import json

import opensim as osim


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--osim", required=True)
    ap.add_argument("--request", required=True)
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    req = json.load(open(a.request))
    model = osim.Model(a.osim)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    coords = [cs.get(c) for c in req["coordinates"]]
    out = {"length": {m: [] for m in req["muscles"]},
           "moment_arm": {m: {c: [] for c in req["coordinates"]} for m in req["muscles"]}}
    for pose in req["poses"]:
        for c, v in zip(coords, pose):
            c.setValue(state, v, False)
        model.realizePosition(state)
        for m in req["muscles"]:
            mus = model.getMuscles().get(m)
            out["length"][m].append(mus.getLength(state))
            for c in coords:
                out["moment_arm"][m][c.getName()].append(mus.computeMomentArm(state, c))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
