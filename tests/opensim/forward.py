#!/usr/bin/env python3
"""Forward integration of colloc's exported model with colloc's controls.

Usage:
    python forward.py --solution DIR [--accuracy A] [--rigid-tendon] [--json OUT.json]

DIR is a colloc output directory of a dynamic solution (model.osim,
states.sto, controls.sto, solution.json). The model is integrated by
OpenSim's Manager (CPodes) from the first row of states.sto (every state: the
prescribed pelvis, the joints, each muscle's activation and normalized
tendon force) to the end of the solution, every muscle's excitation the
column of controls.sto (a PrescribedController with piecewise-linear
functions through colloc's nodes). The muscles are OpenSim's
DeGrooteFregly2016Muscle, not colloc's four-element muscle, so the joint
angles drift from colloc's open loop: that drift is reported, not judged.

With --rigid-tendon every muscle's `ignore_tendon_compliance` is set, the
normalized tendon forces of states.sto are left out and the integrator is
Runge-Kutta-Merson: the work-around for the solutions on which the
compliant-tendon integration fails (docs/opensim.md).

Fails (exit 1) if OpenSim's accelerations at t = 0 are not finite, if the
integration does not reach the end of the solution, or if any state is not
finite at any step the Manager recorded; and if the prescribed pelvis
coordinates leave their functions by more than 1e-5 (the integrator's
constraint tolerance is its accuracy, 1e-4).
"""

import argparse
import bisect
import json
import math
import sys

import opensim as osim


def interp(xs, ys, x):
    """ys at x, linear between the nodes xs (increasing)."""
    k = bisect.bisect_right(xs, x) - 1
    k = min(max(k, 0), len(xs) - 2)
    w = (x - xs[k]) / (xs[k + 1] - xs[k])
    return ys[k] + w * (ys[k + 1] - ys[k])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", required=True, help="colloc output directory")
    ap.add_argument("--json", help="write the drift here")
    ap.add_argument("--accuracy", type=float, default=1e-4)
    ap.add_argument("--rigid-tendon", action="store_true",
                    help="set ignore_tendon_compliance on every muscle (and leave states.sto's "
                         "normalized_tendon_force out): the work-around for the solutions whose "
                         "compliant-tendon integration fails (docs/opensim.md)")
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    d = a.solution
    sol = json.load(open(f"{d}/solution.json"))
    times = sol["time"]
    joints = list(sol["angles"].keys())

    model = osim.Model(f"{d}/model.osim")
    if a.rigid_tendon:
        for k in range(model.getMuscles().getSize()):
            m = osim.DeGrooteFregly2016Muscle.safeDownCast(model.getMuscles().get(k))
            m.set_ignore_tendon_compliance(True)
    controls = osim.TimeSeriesTable(f"{d}/controls.sto")
    ctimes = list(controls.getIndependentColumn())
    ctrl = osim.PrescribedController()
    ctrl.setName("colloc_controls")
    for label in controls.getColumnLabels():
        name = label.split("/")[-1]
        col = controls.getDependentColumn(label)
        f = osim.PiecewiseLinearFunction()
        for i, t in enumerate(ctimes):
            f.addPoint(t, col[i])
        ctrl.addActuator(model.getMuscles().get(name))
        ctrl.prescribeControlForActuator(name, f)
    model.addController(ctrl)
    model.initSystem()
    table = osim.TimeSeriesTable(f"{d}/states.sto")
    if a.rigid_tendon:
        for label in list(table.getColumnLabels()):
            if label.endswith("/normalized_tendon_force"):
                table.removeColumn(label)
    traj = osim.StatesTrajectory.createFromStatesTable(model, table)
    s0 = osim.State(traj.get(0))
    ok = True
    model.realizeAcceleration(s0)
    udot0 = [s0.getUDot().get(i) for i in range(s0.getNU())]
    if not all(math.isfinite(x) for x in udot0):
        ok = False
        print(f"FAIL: accelerations at t = 0 not finite: {udot0}")

    mgr = osim.Manager(model)
    # CPodes (implicit, variable-order BDF): the explicit tendon dynamics
    # of DeGrooteFregly2016Muscle at colloc's low activations are stiff
    # (Runge-Kutta-Merson takes about 2 min for the flagship at 1e-5).
    if not a.rigid_tendon:
        mgr.setIntegratorMethod(osim.Manager.IntegratorMethod_CPodes)
    mgr.setIntegratorAccuracy(a.accuracy)
    mgr.initialize(s0)
    coords = model.getCoordinateSet()
    # One integration to the end (CPodes restarted at every node fails
    # where one call does not); the drift at every step the Manager
    # recorded, against colloc's angles interpolated linearly between nodes.
    s = mgr.integrate(times[-1])
    rows = mgr.getStatesTable()
    labels = list(rows.getColumnLabels())
    col = {lab: k for k, lab in enumerate(labels)}
    drift = {j: 0.0 for j in joints}
    drift_at = {}
    pelvis_err = 0.0
    nonfinite = None
    pelvis_fn = {name: coords.get(name).getPrescribedFunction()
                 for name in ["pelvis_tilt", "pelvis_tx", "pelvis_ty"]}
    for r, t in enumerate(rows.getIndependentColumn()):
        row = rows.getRowAtIndex(r)
        if nonfinite is None and not all(math.isfinite(row[k]) for k in range(row.size())):
            nonfinite = (r, t)
        for j in joints:
            q = row[col[f"/jointset/{j}/{j}_angle/value"]]
            e = abs(q - interp(times, sol["angles"][j], t))
            if not e <= drift[j]:
                drift[j] = e
                drift_at[j] = t
        for name, f in pelvis_fn.items():
            q = row[col[f"/jointset/ground_pelvis/{name}/value"]]
            pelvis_err = max(pelvis_err, abs(q - f.calcValue(osim.Vector(1, t))))
    end = s.getTime()
    if abs(end - times[-1]) > 1e-12:
        ok = False
        print(f"FAIL: the integration stopped at t = {end}, the solution ends at {times[-1]}")
    if nonfinite is not None:
        ok = False
        print(f"FAIL: a state is not finite at step {nonfinite[0]} (t = {nonfinite[1]})")
    if rows.getNumRows() < 2:
        ok = False
        print(f"FAIL: the Manager recorded {rows.getNumRows()} states")
    if not pelvis_err <= 1e-5:
        ok = False
        print(f"FAIL: the pelvis left its prescribed functions by {pelvis_err}")
    print(f"OpenSim {osim.GetVersion()}: integrated {d}/model.osim from t = {times[0]} "
          f"to {end} ({'rigid tendons, Runge-Kutta-Merson' if a.rigid_tendon else 'CPodes'}, "
          f"accuracy {a.accuracy:g}, {rows.getNumRows()} steps recorded)"
          )
    print(f"largest |pelvis coordinate - prescribed function|: {pelvis_err:.3e}")
    for j in joints:
        print(f"open-loop drift of {j}: largest |OpenSim - colloc| {math.degrees(drift[j]):.2f} deg "
              f"(at t = {drift_at.get(j)} s)")
    final = {j: math.degrees(coords.get(f"{j}_angle").getValue(s)) for j in joints}
    want = {j: math.degrees(sol["angles"][j][-1]) for j in joints}
    print("end of swing, deg, OpenSim / colloc: " +
          ", ".join(f"{j} {final[j]:.2f} / {want[j]:.2f}" for j in joints))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"opensim": osim.GetVersion(), "end_time": end, "steps": rows.getNumRows(),
                       "finite": nonfinite is None, "pelvis_error": pelvis_err,
                       "drift_deg": {j: math.degrees(v) for j, v in drift.items()},
                       "final_deg": final}, f, indent=1)
    print("forward integration: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
