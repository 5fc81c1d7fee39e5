#!/usr/bin/env python3
"""Draws the exported OpenSim model in swing poses from OpenSim's computed
positions: body frames, centres of mass and the muscles' current path points
as OpenSim places them (`getTransformInGround`, `findStationLocationInGround`,
`GeometryPath.getCurrentPath`) at states read back from a solution's
states.sto with `StatesTrajectory.createFromStatesTable`.

Usage:
    python tools/osim_render.py --solution DIR --out FIGURE.png [--model DIR/model.osim]

Needs the `opensim` package (PyPI, 4.6) and matplotlib.
"""

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import opensim as osim  # noqa: E402

SEGMENT_COLOR = "0.25"


def xy(v):
    return (v.get(0), v.get(1))


def pose(model, s):
    """Segments (lists of points), centres of mass and muscle paths in ground."""
    model.realizePosition(s)
    bodies = model.getBodySet()
    joints = {}
    coms = {}
    for b in bodies:
        joints[b.getName()] = xy(b.getTransformInGround(s).p())
        coms[b.getName()] = xy(b.findStationLocationInGround(s, b.getMassCenter()))
    # Each moving segment: from its origin (proximal joint) to the next
    # body's origin, or for the last one to the end of its bone.
    names = [b.getName() for b in bodies]
    segments = []
    for i, name in enumerate(names[1:], start=1):
        start = joints[name]
        if i + 1 < len(names):
            end = joints[names[i + 1]]
        else:
            bone = osim.PhysicalOffsetFrame.safeDownCast(
                model.getComponent(f"/bodyset/{name}/{name}_bone"))
            cyl = osim.Cylinder.safeDownCast(bone.get_attached_geometry(0))
            end = xy(bone.findStationLocationInGround(
                s, osim.Vec3(0, cyl.get_half_height(), 0)))
        segments.append((name, start, end))
    paths = {}
    for k in range(model.getMuscles().getSize()):
        m = model.getMuscles().get(k)
        pts = m.getGeometryPath().getCurrentPath(s)
        paths[m.getName()] = [xy(pts.get(i).getLocationInGround(s)) for i in range(pts.getSize())]
    return joints, coms, segments, paths


def draw(ax, model, s, colors, dx=0.0, labels=False, alpha=1.0, lw=2.0):
    joints, coms, segments, paths = pose(model, s)
    sh = lambda p: (p[0] + dx, p[1])  # noqa: E731
    for m, pts in paths.items():
        xs, ys = zip(*[sh(p) for p in pts])
        ax.plot(xs, ys, "-", color=colors[m], lw=lw, alpha=alpha,
                label=m if labels else None, zorder=3)
        ax.plot(xs, ys, ".", color=colors[m], ms=3 * lw, alpha=alpha, zorder=3)
    for name, a, b in segments:
        ax.plot([sh(a)[0], sh(b)[0]], [sh(a)[1], sh(b)[1]], "-", color=SEGMENT_COLOR,
                lw=4 * lw, alpha=0.35 * alpha, solid_capstyle="round", zorder=1)
    for name, p in joints.items():
        ax.plot(*sh(p), "o", color=SEGMENT_COLOR, ms=3 * lw + 1, zorder=2)
    for name, p in coms.items():
        if name != "pelvis":
            ax.plot(*sh(p), "x", color="k", ms=3 * lw, zorder=4)
    return joints


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", required=True, help="colloc output directory")
    ap.add_argument("--model", help="model.osim (default: the one beside the solution)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--poses", type=int, default=6, help="poses in the sequence panel")
    a = ap.parse_args()
    osim.Logger.removeFileSink()
    model = osim.Model(a.model or f"{a.solution}/model.osim")
    model.initSystem()
    sol = json.load(open(f"{a.solution}/solution.json"))
    table = osim.TimeSeriesTable(f"{a.solution}/states.sto")
    traj = osim.StatesTrajectory.createFromStatesTable(model, table)
    time = sol["time"]
    n = traj.getSize()
    muscles = [model.getMuscles().get(k).getName() for k in range(model.getMuscles().getSize())]
    cmap = plt.get_cmap("tab10")
    colors = {m: cmap(k % 10) for k, m in enumerate(muscles)}

    # Mid-swing: the node of largest knee flexion.
    knee = sol["angles"]["knee"]
    mid = min(range(n), key=lambda i: knee[i])

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 6.2),
                                   gridspec_kw={"width_ratios": [1, 2.2]})
    draw(ax1, model, traj.get(mid), colors, labels=True)
    ang = ", ".join(f"{j} {sol['angles'][j][mid] * 57.29577951308232:.1f} deg"
                    for j in sol["angles"])
    ax1.set_title(f"t = {time[mid]:.3f} s (largest knee flexion)\n{ang}", fontsize=10)
    fig.legend(loc="lower center", fontsize=9, frameon=False, ncol=len(muscles),
               handlelength=1.5, columnspacing=1.2)

    step = (n - 1) / (a.poses - 1)
    picks = [round(i * step) for i in range(a.poses)]
    spacing = 0.45
    for k, i in enumerate(picks):
        joints = draw(ax2, model, traj.get(i), colors, dx=k * spacing, lw=1.4)
        hip = joints["pelvis"]
        ax2.text(hip[0] + k * spacing, -0.9, f"t = {time[i]:.3f} s",
                 ha="center", fontsize=9)
    ax2.set_title(f"{a.poses} poses over the swing (toe-off to heel strike), "
                  f"each drawn {spacing} m right of the one before", fontsize=10)
    ax2.set_ylim(-0.95, 0.25)

    for ax in (ax1, ax2):
        ax.set_aspect("equal")
        ax.set_xlabel("x, anterior (m)")
        ax.set_ylabel("y, superior (m)")
        ax.grid(True, lw=0.3, alpha=0.5)
    ax1.margins(0.08)
    fig.suptitle(f"{model.getName()}: the exported model.osim as OpenSim "
                 f"{osim.GetVersion().split('-')[0]} places it at the states of states.sto "
                 f"(solver {sol.get('solver')}, {sol.get('scheme')})\n"
                 "grey: segments and joint centres, x: centres of mass, colours: muscle paths "
                 "through their path points", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}: poses at nodes {mid} and {picks}")


if __name__ == "__main__":
    main()
