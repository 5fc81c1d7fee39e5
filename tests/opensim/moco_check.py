#!/usr/bin/env python3
"""colloc's moco_trajectory.sto in Moco.

Usage:
    python moco_check.py --solution DIR [--json OUT.json]

DIR is a colloc output directory of a dynamic solution. Checks that
`MocoTrajectory(DIR/moco_trajectory.sto)` loads, that `isCompatible` holds
with the `MocoProblemRep` of a `MocoStudy` of DIR/model.osim (the same
state, control and multiplier names), that its states are states.sto's and
its controls controls.sto's, number for number, and that its multipliers
(colloc does not compute them) are nan. Exits 1 if any check fails.
"""

import argparse
import json
import math
import sys

import opensim as osim


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", required=True, help="colloc output directory")
    ap.add_argument("--json", help="write the summary here")
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    d = a.solution
    ok = True

    traj = osim.MocoTrajectory(f"{d}/moco_trajectory.sto")
    study = osim.MocoStudy()
    problem = study.updProblem()
    problem.setModel(osim.Model(f"{d}/model.osim"))
    times = traj.getTime()
    t0, tf = times.get(0), times.get(times.size() - 1)
    problem.setTimeBounds(t0, tf)
    rep = problem.createRep()
    compatible = traj.isCompatible(rep, False, False)
    if not compatible:
        ok = False
        print("FAIL: isCompatible is false:")
        for what, mine, moco in [
            ("states", traj.getStateNames(), rep.createStateInfoNames()),
            ("controls", traj.getControlNames(), rep.createControlInfoNames()),
            ("multipliers", traj.getMultiplierNames(), rep.createMultiplierInfoNames()),
        ]:
            print(f"  {what}: file {sorted(mine)}\n  {what}: Moco {sorted(moco)}")

    # The same numbers as states.sto and controls.sto.
    worst = 0.0
    for file, names, get in [
        ("states.sto", traj.getStateNames(), traj.getStateMat),
        ("controls.sto", traj.getControlNames(), traj.getControlMat),
    ]:
        table = osim.TimeSeriesTable(f"{d}/{file}")
        if table.getNumRows() != traj.getNumTimes():
            ok = False
            print(f"FAIL: {file} has {table.getNumRows()} rows, the trajectory {traj.getNumTimes()}")
            continue
        for name in names:
            col = table.getDependentColumn(name)
            mine = get(name)
            for i in range(table.getNumRows()):
                d_ = abs(float(mine[i]) - col[i])
                if not d_ <= worst:
                    worst = d_
    if worst != 0.0:
        ok = False
        print(f"FAIL: the trajectory differs from states.sto/controls.sto by {worst}")
    for name in traj.getMultiplierNames():
        m = traj.getMultiplierMat(name)
        if not all(math.isnan(float(x)) for x in m):
            ok = False
            print(f"FAIL: multiplier {name} is not nan (colloc does not compute it)")
    print(f"OpenSim {osim.GetVersion()}: MocoTrajectory({d}/moco_trajectory.sto): "
          f"{traj.getNumTimes()} times, {traj.getNumStates()} states, "
          f"{traj.getNumControls()} controls, {traj.getNumMultipliers()} multipliers; "
          f"Moco's problem of model.osim: {rep.getNumStates()} states, "
          f"{rep.getNumControls()} controls, {len(rep.createMultiplierInfoNames())} multipliers; "
          f"isCompatible {compatible}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"opensim": osim.GetVersion(), "compatible": bool(compatible),
                       "states": traj.getNumStates(), "controls": traj.getNumControls(),
                       "multipliers": traj.getNumMultipliers(),
                       "moco_states": rep.getNumStates(),
                       "largest_difference": worst}, f, indent=1)
    print("Moco check: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
