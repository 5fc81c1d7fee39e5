#!/usr/bin/env python3
"""Which OpenSim muscle is closest to colloc's: tendon force at colloc's states.

Usage:
    python tools/osim_muscle_choice.py --solution DIR

DIR is a colloc output directory of a dynamic solution (model.osim,
solution.json). At every node, with colloc's muscle-tendon length L and
fibre length eps L_CE0 (so the tendon length L - eps L_CE0), compares with
colloc's tendon force F_SE and with its force on the bones F_M
(= F_SE + F_PE + F_DE):

- DeGrooteFregly2016Muscle (the exported class): P times its tendon force
  multiplier (`calcTendonForceMultiplier`) at that tendon length;
- Thelen2003Muscle with the same maximum isometric force, optimal fibre
  length, tendon slack length and tendon strain at P (`FmaxTendonStrain`):
  OpenSim's `getTendonForce` at the state with that fibre length
  (`setFiberLength`) and colloc's active state as activation.

Prints the largest and RMS difference per muscle, N. Needs the `opensim`
package (PyPI, 4.6).
"""

import argparse
import json
import math
import os
import re
import tempfile

import opensim as osim

DGF_ONLY = ["ignore_tendon_compliance", "ignore_activation_dynamics", "fiber_damping",
            "passive_fiber_strain_at_one_norm_force", "ignore_passive_fiber_force",
            "tendon_compliance_dynamics_mode", "default_activation"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", required=True)
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    d = a.solution
    sol = json.load(open(f"{d}/solution.json"))
    dgf_model = osim.Model(f"{d}/model.osim")
    dgf_model.initSystem()
    tmp = tempfile.TemporaryDirectory()
    path = os.path.join(tmp.name, "model_thelen.osim")
    with open(f"{d}/model.osim") as f:
        xml = f.read()
    xml = xml.replace("DeGrooteFregly2016Muscle", "Thelen2003Muscle")
    xml = xml.replace("tendon_strain_at_one_norm_force>", "FmaxTendonStrain>")
    for tag in DGF_ONLY:
        xml = re.sub(rf"\s*<{tag}>[^<]*</{tag}>", "", xml)
    # Thelen's smallest control is its minimum activation, 0.01.
    xml = xml.replace("<min_control>0</min_control>", "<min_control>0.01</min_control>")
    with open(path, "w") as f:
        f.write(xml)
    th_model = osim.Model(path)
    s = th_model.initSystem()
    coords = th_model.getCoordinateSet()
    joints = list(sol["angles"].keys())
    print(f"OpenSim {osim.GetVersion()}; {d}: {len(sol['time'])} nodes; differences "
          "OpenSim - colloc, N: largest |.| / RMS")
    print(f"{'muscle':18s} {'P (N)':>6s} | {'vs F_SE: Thelen':>16s} {'DGF':>16s} | "
          f"{'vs F_M: Thelen':>16s} {'DGF':>16s}")
    totals = {"thelen": 0, "dgf": 0}
    for k in range(dgf_model.getMuscles().getSize()):
        dg = osim.DeGrooteFregly2016Muscle.safeDownCast(dgf_model.getMuscles().get(k))
        name = dg.getName()
        th = osim.Thelen2003Muscle.safeDownCast(th_model.getMuscles().get(name))
        p, lts, l0 = dg.getMaxIsometricForce(), dg.getTendonSlackLength(), dg.getOptimalFiberLength()
        ms = sol["muscles"][name]
        diff = {"thelen_se": [], "dgf_se": [], "thelen_m": [], "dgf_m": []}
        for i, t in enumerate(sol["time"]):
            s.setTime(t)
            for j in joints:
                coords.get(f"{j}_angle").setValue(s, sol["angles"][j][i], False)
            for c in ["pelvis_tilt", "pelvis_tx", "pelvis_ty"]:
                f = coords.get(c).getPrescribedFunction()
                coords.get(c).setValue(s, f.calcValue(osim.Vector(1, t)), False)
            th_model.assemble(s)
            lf = ms["ce_length_norm"][i] * l0
            th.setActivation(s, ms["active_state"][i])
            th.setFiberLength(s, lf)
            th_model.realizeDynamics(s)
            assert abs(th.getLength(s) - ms["length"][i]) < 1e-9, (name, i)
            ft = th.getTendonForce(s)
            fd = p * dg.calcTendonForceMultiplier((ms["length"][i] - lf) / lts)
            diff["thelen_se"].append(ft - ms["tendon_force"][i])
            diff["dgf_se"].append(fd - ms["tendon_force"][i])
            diff["thelen_m"].append(ft - ms["force"][i])
            diff["dgf_m"].append(fd - ms["force"][i])
        stat = {key: (max(abs(x) for x in v), math.sqrt(sum(x * x for x in v) / len(v)))
                for key, v in diff.items()}
        fmt = lambda key: f"{stat[key][0]:7.1f} / {stat[key][1]:6.1f}"
        print(f"{name:18s} {p:6.0f} | {fmt('thelen_se'):>16s} {fmt('dgf_se'):>16s} | "
              f"{fmt('thelen_m'):>16s} {fmt('dgf_m'):>16s}")
        totals["thelen" if stat["thelen_se"][1] < stat["dgf_se"][1] else "dgf"] += 1
    print(f"closer tendon force (RMS vs F_SE): DeGrooteFregly2016Muscle for {totals['dgf']} "
          f"muscles, Thelen2003Muscle for {totals['thelen']}")


if __name__ == "__main__":
    main()
