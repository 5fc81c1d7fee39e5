#!/usr/bin/env python3
"""The convergence matrix of docs/convergence.md from mesh studies.

    python3 tools/convergence_matrix.py DIR...

Each DIR is the output of `colloc bench PROBLEM --study mesh --cold`
(its mesh_study.csv). Prints, per problem and scheme, one cell per mesh:
the cold solve's iterations (a+b: Hermite-Simpson after its trapezoidal
start) / the iterations warm-started from the next coarser mesh, `!` when
a solve did not succeed; then the checks the issue asks for: every cell
solved, the 401-node (finest) cold count within twice the 101-node count,
and each warm start in fewer iterations than its cold solve. Standard
library only.
"""

import csv
import os
import sys


def cell(status, it, stage):
    if it == "":
        return "n/a"
    s = f"{stage}+{it}" if stage else it
    return s if status == "solved" else f"{s}!"


def total(it, stage):
    return int(it) + (int(stage) if stage else 0)


def main(dirs):
    rows = []
    for d in dirs:
        with open(os.path.join(d, "mesh_study.csv"), newline="") as f:
            rows.extend(csv.DictReader(f))
    nodes = sorted({int(r["nodes"]) for r in rows})
    head = ["problem", "scheme"] + [str(n) for n in nodes] + ["all solved", "finest / 101 (cold)", "warm < cold"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * 2 + "---:|" * len(nodes) + "---|" * 3)
    groups = []
    for r in rows:
        k = (r["problem"], r["scheme"])
        if k not in groups:
            groups.append(k)
    bad = 0
    for k in groups:
        rs = {int(r["nodes"]): r for r in rows if (r["problem"], r["scheme"]) == k}
        cells = []
        for n in nodes:
            r = rs.get(n)
            if r is None:
                cells.append("-")
                continue
            cold = cell(r["cold_status"], r["cold_iterations"], r["cold_start_stage_iterations"])
            warm = cell(r["status"], r["iterations"], r["start_stage_iterations"]) if r["warm_from_nodes"] else "-"
            cells.append(f"{cold} / {warm}")
        solved = all(r["status"] == "solved" and r["cold_status"] in ("solved", "") for r in rs.values())
        finest = max(rs)
        ratio = "n/a"
        if 101 in rs and finest > 101 and rs[finest]["cold_iterations"]:
            a = total(rs[finest]["cold_iterations"], rs[finest]["cold_start_stage_iterations"])
            b = total(rs[101]["cold_iterations"], rs[101]["cold_start_stage_iterations"])
            ratio = f"{a / b:.2f}"
        warm_wins = [r for r in rs.values() if r["warm_from_nodes"] and r["cold_iterations"]]
        fewer = sum(total(r["iterations"], r["start_stage_iterations"]) < total(r["cold_iterations"], r["cold_start_stage_iterations"]) for r in warm_wins)
        bad += (not solved)
        print("| " + " | ".join([k[0], k[1]] + cells + ["yes" if solved else "**no**", ratio, f"{fewer} of {len(warm_wins)}"]) + " |")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1:]))
