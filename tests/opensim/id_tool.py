#!/usr/bin/env python3
"""OpenSim's inverse-dynamics tool on colloc's coordinates.mot.

Usage:
    python id_tool.py --solution DIR --out WORKDIR [--json OUT.json]

DIR is a colloc output directory (model.osim, coordinates.mot,
solution.json). Runs `InverseDynamicsTool` as a user would after IK: the
model, coordinates.mot as its coordinates file (matched by name), no
filter (lowpass_cutoff_frequency -1), the muscles excluded, results
written into WORKDIR. Compares each joint's generalized force
(`<joint>_angle_moment`) with colloc's A(q) q'' + b(q, q', t)
(solution.json `inverse_dynamics`) at every node. The tool differentiates
the coordinates itself (GCV splines through the nodes) where colloc uses
its state equations' q'', so the two agree to the splines' accuracy, not
to rounding: fails (exit 1) if the tool leaves out a coordinate or a node,
or if the largest difference away from the first and last 5 nodes (where
a spline's second derivative is least accurate) exceeds --tolerance N m.
"""

import argparse
import json
import math
import os
import sys

import opensim as osim


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", required=True, help="colloc output directory")
    ap.add_argument("--out", required=True, help="directory for the tool's results")
    ap.add_argument("--json", help="write the differences here")
    ap.add_argument("--tolerance", type=float, default=1.0, help="N m")
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    d = a.solution
    sol = json.load(open(f"{d}/solution.json"))
    times = sol["time"]
    joints = list(sol["angles"].keys())
    ok = True

    model = osim.Model(f"{d}/model.osim")
    model.initSystem()
    mot = osim.TimeSeriesTable(f"{d}/coordinates.mot")
    names = [c.getName() for c in model.getCoordinateSet()]
    missing = [n for n in names if n not in list(mot.getColumnLabels())]
    if missing:
        ok = False
        print(f"FAIL: coordinates.mot has no column for {missing}")

    tool = osim.InverseDynamicsTool()
    tool.setModel(model)
    tool.setCoordinatesFileName(os.path.abspath(f"{d}/coordinates.mot"))
    tool.setLowpassCutoffFrequency(-1)
    tool.setStartTime(times[0])
    tool.setEndTime(times[-1])
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    os.makedirs(a.out, exist_ok=True)
    tool.setResultsDir(os.path.abspath(a.out))
    tool.setOutputGenForceFileName("inverse_dynamics.sto")
    if not tool.run():
        ok = False
        print("FAIL: InverseDynamicsTool.run() returned false")
    res = osim.TimeSeriesTable(os.path.join(a.out, "inverse_dynamics.sto"))
    rt = list(res.getIndependentColumn())
    if len(rt) != len(times) or max(abs(x - y) for x, y in zip(rt, times)) > 1e-9:
        ok = False
        print(f"FAIL: the tool's {len(rt)} times are not the solution's {len(times)} nodes")
    edge = 5
    diffs = {}
    for j in joints:
        col = res.getDependentColumn(f"{j}_angle_moment")
        want = sol["inverse_dynamics"][j]
        e = [col[i] - want[i] for i in range(min(len(rt), len(times)))]
        inner = e[edge:len(e) - edge]
        diffs[j] = {
            "max_N_m": max(abs(x) for x in e),
            "max_inner_N_m": max(abs(x) for x in inner),
            "rms_inner_N_m": math.sqrt(sum(x * x for x in inner) / len(inner)),
            "peak_moment_N_m": max(abs(x) for x in want),
        }
        if not diffs[j]["max_inner_N_m"] <= a.tolerance:
            ok = False
            print(f"FAIL: {j}: the tool and colloc differ by {diffs[j]['max_inner_N_m']:.3g} N m "
                  f"away from the ends (tolerance {a.tolerance:g})")
    print(f"OpenSim {osim.GetVersion()}: InverseDynamicsTool on {d}/coordinates.mot "
          f"({len(names)} coordinates matched by name, {len(rt)} times)")
    for j, v in diffs.items():
        print(f"{j}: |tool - colloc| largest {v['max_N_m']:.3g} N m, "
              f"nodes {edge}..{len(times) - 1 - edge}: largest {v['max_inner_N_m']:.3g}, "
              f"RMS {v['rms_inner_N_m']:.3g} N m (peak |moment| {v['peak_moment_N_m']:.3g} N m)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"opensim": osim.GetVersion(), "nodes": len(times), "edge": edge,
                       "joints": diffs}, f, indent=1)
    print("inverse-dynamics tool: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
