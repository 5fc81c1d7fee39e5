#!/usr/bin/env python3
"""OpenSim as an independent check of colloc's model.

Usage:
    python check.py --problem PROBLEM.json --model model.osim --solution DIR [--json OUT.json]

DIR is a colloc output directory of a solution of PROBLEM (solution.json,
states.sto), dynamic or static. model.osim is `colloc export-osim PROBLEM`.
Needs the `opensim` package (PyPI, 4.6) and nothing else. Checks, at every
node of the solution:

- the model's total mass and each body's mass, centre of mass and z moment
  of inertia equal the problem file's (the pelvis: 1 g, see PELVIS_MASS);
- `StatesTrajectory.createFromStatesTable` accepts states.sto with the model,
  and the pelvis states in it are what the model's prescribed functions give
  (any OpenSim function: the paper's Sine, or an imported trial's
  PolynomialFunctions);
- for a dynamic solution, OpenSim's tendon force at the states of
  states.sto (its normalized_tendon_force is colloc's F_SE / P) is colloc's
  F_SE (solution.json `muscles.<m>.tendon_force`), to 1e-12 relative;
- OpenSim's muscle-tendon lengths and moment arms (`computeMomentArm`, which
  is -dL/dq like colloc's) equal colloc's (solution.json `muscles.<m>.length`
  and `moment_arm`; 0 at joints a muscle does not cross), to 1e-9 m;
- OpenSim's inverse dynamics (`InverseDynamicsSolver`, muscles disabled,
  with colloc's q, q', q'' and the prescribed pelvis accelerations) equals
  colloc's A(q) q'' + b(q, q', t) (solution.json `inverse_dynamics`), to
  1e-6 N m.

Prints the largest differences and exits 1 if any check fails.
"""

import argparse
import json
import math
import sys

import opensim as osim

LENGTH_TOL = 1e-9  # m
MOMENT_TOL = 1e-6  # N m
MASS_TOL = 1e-12  # relative
# The exported pelvis's mass and inertia (src/interop/osim.rs PELVIS_MASS,
# PELVIS_INERTIA): a massless pelvis makes OpenSim's mass matrix singular.
PELVIS_MASS = 1e-3  # kg
PELVIS_INERTIA = 1e-5  # kg m^2


def fail(msg):
    print(f"FAIL: {msg}")
    return False


def coordinate_index(model, state):
    """Index into the state's U of each coordinate, by name."""
    out = {}
    for c in model.getCoordinateSet():
        state.updU().setToZero()
        c.setSpeedValue(state, 1.0)
        u = state.getU()
        hits = [i for i in range(u.size()) if u.get(i) != 0.0]
        assert len(hits) == 1, (c.getName(), hits)
        out[c.getName()] = hits[0]
    state.updU().setToZero()
    return out


def check_masses(model, state, problem):
    ok = True
    segs = problem["linkage"]["segments"]
    total = PELVIS_MASS + sum(s["mass_kg"] for s in segs)
    m = model.getTotalMass(state)
    diffs = {"total_mass_kg": abs(m - total)}
    if abs(m - total) > MASS_TOL * total:
        ok = fail(f"total mass {m} kg, problem {total} kg")
    bodies = model.getBodySet()
    for s in segs:
        b = bodies.get(s["name"])
        com = b.getMassCenter()
        inertia = b.getInertia().getMoments()
        for what, got, want in [
            ("mass", b.getMass(), s["mass_kg"]),
            ("com x", com.get(0), s["com_m"][0]),
            ("com y", com.get(1), s["com_m"][1]),
            ("com z", com.get(2), 0.0),
            ("inertia zz", inertia.get(2), s["inertia_kg_m2"]),
        ]:
            d = abs(got - want)
            diffs[f"{s['name']} {what}"] = d
            if d > MASS_TOL * max(1.0, abs(want)):
                ok = fail(f"{s['name']} {what}: OpenSim {got}, problem {want}")
    pelvis = bodies.get("pelvis")
    moments = pelvis.getInertia().getMoments()
    if pelvis.getMass() != PELVIS_MASS or any(moments.get(k) != PELVIS_INERTIA for k in range(3)):
        ok = fail(f"pelvis mass {pelvis.getMass()} kg, inertia {moments}: expected "
                  f"{PELVIS_MASS} kg and {PELVIS_INERTIA} kg m^2 (prescribed, 1 g)")
    return ok, diffs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--solution", required=True, help="colloc output directory")
    ap.add_argument("--json", help="write the largest differences here")
    a = ap.parse_args()

    # OpenSim logs to opensim.log in the working directory too: not here.
    osim.Logger.removeFileSink()
    problem = json.load(open(a.problem))
    sol = json.load(open(f"{a.solution}/solution.json"))
    ok = True

    model = osim.Model(a.model)
    state = model.initSystem()
    print(f"OpenSim {osim.GetVersion()}: {a.model}, {model.getNumBodies()} bodies, "
          f"{model.getNumCoordinates()} coordinates, {model.getMuscles().getSize()} muscles")
    good, mass_diffs = check_masses(model, state, problem)
    ok &= good

    # states.sto plays back on the model: every state of it for a dynamic
    # solution; a static one has no muscle states (OpenSim's defaults fill in).
    dynamic = all("ce_length_norm" in ms for ms in sol["muscles"].values())
    table = osim.TimeSeriesTable(f"{a.solution}/states.sto")
    traj = osim.StatesTrajectory.createFromStatesTable(model, table, not dynamic)
    n = len(sol["time"])
    print(f"states.sto: {table.getNumColumns()} columns, {table.getNumRows()} rows, "
          f"{'every state' if dynamic else 'no muscle states (a static solution)'}")
    if traj.getSize() != n:
        ok = fail(f"states.sto gives {traj.getSize()} states, the solution has {n} nodes")

    coords = model.getCoordinateSet()
    pelvis = ["pelvis_tilt", "pelvis_tx", "pelvis_ty"]
    joints = list(sol["angles"].keys())
    muscles = list(sol["muscles"].keys())
    idx = coordinate_index(model, state)

    # The inverse-dynamics model: the same file, muscles disabled.
    id_model = osim.Model(a.model)
    for k in range(id_model.getMuscles().getSize()):
        id_model.getMuscles().get(k).set_appliesForce(False)
    id_state = id_model.initSystem()
    id_coords = id_model.getCoordinateSet()
    id_idx = coordinate_index(id_model, id_state)
    solver = osim.InverseDynamicsSolver(id_model)

    worst = {"length_m": 0.0, "moment_arm_m": 0.0, "moment_N_m": 0.0, "pelvis_state": 0.0,
             "tendon_force_N": 0.0}
    where = {}

    def note(key, d, at):
        if d > worst[key] or math.isnan(d):
            worst[key] = d
            where[key] = at

    for i in range(n):
        t = sol["time"][i]
        s = traj.get(i)
        if abs(s.getTime() - t) > 1e-12:
            ok = fail(f"node {i}: states.sto time {s.getTime()}, solution {t}")
        model.realizePosition(s)
        # The pelvis states written are the prescribed motion.
        for name in pelvis:
            c = coords.get(name)
            f = c.getPrescribedFunction()
            x = osim.Vector(1, t)
            want_q = f.calcValue(x)
            want_u = f.calcDerivative(osim.StdVectorInt([0]), x)
            note("pelvis_state", abs(c.getValue(s) - want_q), (i, name, "value"))
            note("pelvis_state", abs(c.getSpeedValue(s) - want_u), (i, name, "speed"))
        for j in joints:
            c = coords.get(f"{j}_angle")
            d = abs(c.getValue(s) - sol["angles"][j][i])
            if d > 0.0:
                ok = fail(f"node {i}: {j} angle in states.sto differs from solution.json by {d}")
        if dynamic:
            model.realizeDynamics(s)
        for m in muscles:
            mus = model.getMuscles().get(m)
            if dynamic:
                # states.sto's normalized_tendon_force is colloc's F_SE / P.
                want = sol["muscles"][m]["tendon_force"][i]
                note("tendon_force_N", abs(mus.getTendonForce(s) - want) / max(1.0, abs(want)),
                     (i, m))
            note("length_m", abs(mus.getLength(s) - sol["muscles"][m]["length"][i]), (i, m))
            arms = sol["muscles"][m]["moment_arm"]
            for j in joints:
                want = arms[j][i] if j in arms else 0.0
                got = mus.computeMomentArm(s, coords.get(f"{j}_angle"))
                note("moment_arm_m", abs(got - want), (i, m, j))

        # Inverse dynamics at colloc's q, q', q'' and the prescribed pelvis motion.
        id_state.setTime(t)
        udot = osim.Vector(id_state.getNU(), 0.0)
        for name in pelvis:
            c = id_coords.get(name)
            f = c.getPrescribedFunction()
            x = osim.Vector(1, t)
            c.setValue(id_state, f.calcValue(x), False)
            c.setSpeedValue(id_state, f.calcDerivative(osim.StdVectorInt([0]), x))
            udot.set(id_idx[name], f.calcDerivative(osim.StdVectorInt([0, 0]), x))
        for j in joints:
            c = id_coords.get(f"{j}_angle")
            c.setValue(id_state, sol["angles"][j][i], False)
            c.setSpeedValue(id_state, sol["velocities"][j][i])
            udot.set(id_idx[f"{j}_angle"], sol["accelerations"][j][i])
        id_model.realizeVelocity(id_state)
        tau = solver.solve(id_state, udot)
        for j in joints:
            got = tau.get(id_idx[f"{j}_angle"])
            note("moment_N_m", abs(got - sol["inverse_dynamics"][j][i]), (i, j))

    print(f"nodes: {n}, joints: {', '.join(joints)}, muscles: {len(muscles)}")
    print(f"largest |mass or inertia difference|: {max(mass_diffs.values()):.3e}")
    print(f"largest |pelvis state - prescribed function|: {worst['pelvis_state']:.3e} "
          f"(at {where.get('pelvis_state')})")
    print(f"largest |muscle-tendon length difference|: {worst['length_m']:.3e} m "
          f"(at node, muscle {where.get('length_m')})")
    print(f"largest |moment arm difference|: {worst['moment_arm_m']:.3e} m "
          f"(at node, muscle, joint {where.get('moment_arm_m')})")
    print(f"largest |inverse-dynamics moment difference|: {worst['moment_N_m']:.3e} N m "
          f"(at node, joint {where.get('moment_N_m')})")
    if dynamic:
        print(f"largest |OpenSim tendon force - colloc F_SE| (relative to max(1 N, F_SE)) "
              f"at states.sto: {worst['tendon_force_N']:.3e} (at {where.get('tendon_force_N')})")
    for key, tol in [("length_m", LENGTH_TOL), ("moment_arm_m", LENGTH_TOL),
                     ("moment_N_m", MOMENT_TOL), ("pelvis_state", 1e-12),
                     ("tendon_force_N", 1e-12)]:
        if not worst[key] <= tol:
            ok = fail(f"{key}: largest difference {worst[key]:.3e} over the tolerance {tol:g}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"opensim": osim.GetVersion(), "nodes": n, "largest": worst,
                       "where": {k: list(v) for k, v in where.items()},
                       "mass": mass_diffs}, f, indent=1)
    print("OpenSim check: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
