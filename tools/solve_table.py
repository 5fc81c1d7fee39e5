#!/usr/bin/env python3
"""docs/performance.md's table of cold and warm solves (issue 9).

For every shipped problem, both schemes and several meshes: a cold
`colloc run` and a re-solve warm-started from its own solution, each
REPEATS times (median wall time of the whole `colloc run` process), with
Ipopt's own timing statistics (`print_timing_statistics yes`) split into
the linear solver (MUMPS: factorizations and back-solves, Ipopt's
`PDSystemSolverTotal` less the callbacks it calls), colloc's callbacks
(Ipopt's `Function Evaluations`) and the rest of Ipopt.

    python3 tools/solve_table.py [--colloc target/release/colloc] [--repeats 5]
                                 [--nodes 26,51,101,201] [--problems A.json,B.json]
                                 [--out colloc-out/solve-table]

A Hermite-Simpson run from the trapezoidal start (its default) counts both
solves: iterations as `56+12`, times summed. Run from the repository root
on an otherwise idle machine. Prints Markdown;
writes solve_table.md and solve_table.csv into --out.
"""

import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys
import time

PROBLEMS = [
    "problems/davy_audu_1987.json",
    "problems/davy_audu_1987_low_knee_damping.json",
    "problems/knee_small.json",
]
SCHEMES = ["trapezoidal", "hermite-simpson"]
TIMING = re.compile(r"^\s*([A-Za-z][A-Za-z0-9 ]*?)\.*:\s+([0-9.]+) \(sys:\s+([0-9.]+) wall:\s+([0-9.]+)\)")


def timing_statistics(log):
    """Ipopt's timing statistics: name -> wall seconds, summed over the
    run's solves (a Hermite-Simpson run from the trapezoidal start prints
    them twice)."""
    out = {}
    for line in log.splitlines():
        m = TIMING.match(line)
        if m:
            name = m.group(1).strip()
            out[name] = out.get(name, 0.0) + float(m.group(4))
    return out


def run(colloc, problem, scheme, nodes, out, warm=None):
    args = [colloc, "run", problem, "--scheme", scheme, "--nodes", str(nodes),
            "--out", out, "--ipopt", "print_timing_statistics=yes"]
    if warm:
        args += ["--warm-start", warm]
    t = time.perf_counter()
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t
    with open(os.path.join(out, "solution.json")) as f:
        sol = json.load(f)
    if p.returncode != 0:
        print(f"warning: {' '.join(args)} exited {p.returncode}: {sol['message']}", file=sys.stderr)
    return wall, sol, timing_statistics(p.stdout)


def measure(colloc, problem, scheme, nodes, repeats, root):
    name = os.path.splitext(os.path.basename(problem))[0]
    base = os.path.join(root, f"{name}-{scheme}-{nodes}")
    cold = [run(colloc, problem, scheme, nodes, f"{base}-cold{r}") for r in range(repeats)]
    own = os.path.join(f"{base}-cold0", "solution.json")
    warm = [run(colloc, problem, scheme, nodes, f"{base}-warm{r}", own) for r in range(repeats)]

    def summary(runs):
        walls = [w for w, _, _ in runs]
        _, sol, st = runs[walls.index(sorted(walls)[len(walls) // 2])]
        total = st.get("OverallAlgorithm", 0.0)
        evals = st.get("Function Evaluations", 0.0)
        # The PD system solver's time includes no callbacks: it is the
        # linear solver's (MUMPS) with Ipopt's bookkeeping around it.
        linear = st.get("PDSystemSolverTotal", 0.0)
        stage = sol["ipopt"].get("start_stage")
        return {
            "status": sol["status"],
            # A staged run's iterations: the trapezoidal start's + its own.
            "iterations": f"{stage['iterations']}+{sol['iterations']}" if stage else sol["iterations"],
            "objective": sol["objective"]["total"],
            "wall": statistics.median(walls),
            "wall_min": min(walls),
            "wall_max": max(walls),
            "setup": sol["ipopt"].get("setup_time_s", 0.0),
            "ipopt": total,
            "linear": linear / total if total else 0.0,
            "callbacks": evals / total if total else 0.0,
        }

    return summary(cold), summary(warm)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--colloc", default="target/release/colloc")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--nodes", default="26,51,101,201")
    ap.add_argument("--out", default="colloc-out/solve-table")
    ap.add_argument("--problems", default=",".join(PROBLEMS), help="comma-separated problem files")
    a = ap.parse_args()
    nodes = [int(n) for n in a.nodes.split(",")]
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for problem in a.problems.split(","):
        for scheme in SCHEMES:
            for n in nodes:
                cold, warm = measure(a.colloc, problem, scheme, n, a.repeats, a.out)
                rows.append((os.path.basename(problem), scheme, n, cold, warm))
                print(f"{problem} {scheme} {n}: cold {cold['iterations']} it {cold['wall']:.2f} s, "
                      f"warm {warm['iterations']} it {warm['wall']:.2f} s", file=sys.stderr)
    head = ("| problem | scheme | nodes | cold: iterations | cold: wall time (s), median [min, max] "
            "| set-up (s) | Ipopt (s) | KKT solves (MUMPS) | colloc's callbacks | rest of Ipopt "
            "| warm from its own solution: iterations | warm: wall time (s) |")
    lines = [head, "|" + "---|" * 12]
    for p, s, n, c, w in rows:
        lines.append(
            f"| {p} | {s} | {n} | {c['iterations']} | {c['wall']:.2f} [{c['wall_min']:.2f}, {c['wall_max']:.2f}] "
            f"| {c['setup']:.3f} | {c['ipopt']:.2f} | {100 * c['linear']:.0f} % | {100 * c['callbacks']:.0f} % "
            f"| {100 * (1 - c['linear'] - c['callbacks']):.0f} % | {w['iterations']} | {w['wall']:.2f} |")
    md = "\n".join(lines) + "\n"
    print(md)
    with open(os.path.join(a.out, "solve_table.md"), "w") as f:
        f.write(md)
    with open(os.path.join(a.out, "solve_table.csv"), "w", newline="") as f:
        w = csv.writer(f)
        keys = ["status", "iterations", "objective", "wall", "wall_min", "wall_max", "setup", "ipopt", "linear", "callbacks"]
        w.writerow(["problem", "scheme", "nodes"] + [f"cold_{k}" for k in keys] + [f"warm_{k}" for k in keys])
        for p, s, n, c, wm in rows:
            w.writerow([p, s, n] + [c[k] for k in keys] + [wm[k] for k in keys])


if __name__ == "__main__":
    main()
