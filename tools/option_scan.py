#!/usr/bin/env python3
"""Ipopt options measured across every shipped problem (issue 9).

Solves each shipped problem with both schemes at several meshes, cold,
once per alternative set of Ipopt options, and prints the iterations as a
Markdown table (docs/performance.md's table of `mu_max`). Each alternative is a
label and options, `LABEL:NAME=VALUE,NAME=VALUE` (`LABEL:` alone: colloc's
defaults); an entry `--FLAG=VALUE` is passed to `colloc run` as that flag
(`--start=constant`). A staged run (Hermite-Simpson from the trapezoidal
solution) shows both solves' iterations, `56+12`; with --time each cell
also gives the run's solve time (both solves), which depends on the load. A cell is marked with `*` when the run reached an objective more
than 1e-6 (relative) from the first alternative's (whether or not that one
converged), `!` when it did not converge; `failed (...)` when the run wrote
no solution. Each run's output directory is emptied before it solves.

    python3 tools/option_scan.py [--colloc target/release/colloc]
        [--nodes 26,51,101,201] [--problems A.json,B.json] [--schemes S,S]
        [--alt LABEL:NAME=VALUE,...]... [--out colloc-out/option-scan] [--time]
        [--shim mumps_shim.so]

With --shim (tools/kkt/mumps_shim.c built as its header says) every run
counts MUMPS's numerical factorizations and back-solves: each cell adds
`[factorizations/back-solves]`, and a last line gives each alternative's
KKT work against the first one's over the cases where every alternative
converged: the sum over cases of nodes x (4.4 x factorizations +
back-solves), twice the nodes for Hermite-Simpson (on the flagship at 101
nodes a factorization counts about 4.4 times a back-solve's instructions
under callgrind). Counts, like iterations, do not depend on the load.

Without --alt: Ipopt's own barrier cap and refinement (`mu_max 1e5,
min_refinement_steps 1`, which reproduce Ipopt's defaults on these
problems), colloc's defaults, and other caps, all from the constant start. Iteration counts do not
depend on the machine's load, so this can run beside other work; it
writes option_scan.md and option_scan.csv into --out.
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from solve_table import PROBLEMS, SCHEMES  # noqa: E402  the same problems and schemes
# docs/performance.md's table of barrier caps, from the constant start (it was
# measured before Hermite-Simpson started from the trapezoidal solution).
ALTERNATIVES = [
    "Ipopt's own (mu_max 1e5, min_refinement_steps 1):mu_max=1e5,min_refinement_steps=1,--start=constant",
    "mu_max 1e-1:mu_max=1e-1,--start=constant",
    "mu_max 3e-3:mu_max=3e-3,--start=constant",
    "colloc's defaults (mu_max 1e-3, min_refinement_steps 0):--start=constant",
    "mu_max 3e-4:mu_max=3e-4,--start=constant",
    "mu_max 1e-4:mu_max=1e-4,--start=constant",
]


def parse_alt(text):
    label, _, opts = text.partition(":")
    args = []
    for kv in filter(None, opts.split(",")):
        kv = kv.strip()
        if kv.startswith("--"):
            args += kv.split("=", 1)
        else:
            args += ["--ipopt", kv]
    return label.strip(), args


SHIM_LINE = re.compile(r"mumps-shim: (\d+) factorizations [0-9.]+ s, (\d+) solves")
FACTORIZATION_WEIGHT = 4.4


def solve(colloc, problem, scheme, nodes, args, out, shim=None):
    shutil.rmtree(out, ignore_errors=True)
    cmd = [colloc, "run", problem, "-q", "--scheme", scheme, "--nodes", str(nodes), "--out", out]
    env = dict(os.environ, LD_PRELOAD=os.path.abspath(shim)) if shim else None
    proc = subprocess.run(cmd + args, capture_output=True, text=True, env=env)
    counts = SHIM_LINE.search(proc.stderr) if shim else None
    try:
        with open(os.path.join(out, "solution.json")) as f:
            sol = json.load(f)
    except (OSError, ValueError):
        return {"status": "no solution", "exit": proc.returncode, "stderr": proc.stderr[-300:]}
    stage = sol["ipopt"].get("start_stage")
    return {
        "status": sol["ipopt"]["status"],
        "iterations": sol["iterations"],
        "start_iterations": stage["iterations"] if stage else None,
        "objective": sol["objective"]["total"],
        "solve_time_s": sol["solve_time_s"],
        "exit": proc.returncode,
        "factorizations": int(counts.group(1)) if counts else None,
        "solves": int(counts.group(2)) if counts else None,
    }


def kkt_work(scheme, nodes, r):
    """A run's KKT work in back-solve units (see the module's doc)."""
    points = nodes * (2 if scheme == "hermite-simpson" else 1)
    return points * (FACTORIZATION_WEIGHT * r["factorizations"] + r["solves"])


def cell(r, ref, time=False):
    if "iterations" not in r:
        return "failed (" + r["status"] + ")"
    s = str(r["iterations"])
    if r.get("start_iterations") is not None:
        s = f"{r['start_iterations']}+{s}"
    if r["status"] != "Solve_Succeeded":
        s += "!"
    elif ref and "objective" in ref and abs(r["objective"] - ref["objective"]) > 1e-6 * abs(ref["objective"]):
        s += "*"
    if r.get("factorizations") is not None:
        s += f" [{r['factorizations']}/{r['solves']}]"
    if time:
        s += f" ({r['solve_time_s']:.2f} s)"
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--colloc", default="target/release/colloc")
    ap.add_argument("--nodes", default="26,51,101,201")
    ap.add_argument("--problems", default=",".join(PROBLEMS))
    ap.add_argument("--schemes", default=",".join(SCHEMES))
    ap.add_argument("--alt", action="append", help="LABEL:NAME=VALUE,... (repeatable)")
    ap.add_argument("--out", default="colloc-out/option-scan")
    ap.add_argument("--time", action="store_true", help="also show each run's solve time")
    ap.add_argument("--shim", help="the MUMPS shim (mumps_shim.so): count factorizations and back-solves")
    a = ap.parse_args()
    alts = [parse_alt(t) for t in (a.alt or ALTERNATIVES)]
    nodes = [int(n) for n in a.nodes.split(",")]
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for problem in a.problems.split(","):
        for scheme in a.schemes.split(","):
            for n in nodes:
                results = []
                for i, (label, args) in enumerate(alts):
                    out = os.path.join(a.out, "runs", f"{os.path.basename(problem)}-{scheme}-{n}-{i}")
                    results.append(solve(a.colloc, problem, scheme, n, args, out, a.shim))
                    print(problem, scheme, n, label, results[-1], file=sys.stderr)
                rows.append((problem, scheme, n, results))
    head = ["problem", "scheme", "nodes"] + [label for label, _ in alts]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 3 + "---:|" * len(alts)]
    with open(os.path.join(a.out, "option_scan.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["problem", "scheme", "nodes", "alternative", "status", "start_iterations", "iterations", "objective", "solve_time_s", "exit", "factorizations", "solves"])
        for problem, scheme, n, results in rows:
            ref = results[0]
            cells = [cell(r, ref, a.time) for r in results]
            lines.append(f"| {os.path.basename(problem)} | {scheme} | {n} | " + " | ".join(cells) + " |")
            for (label, _), r in zip(alts, results):
                w.writerow([problem, scheme, n, label, r.get("status"), r.get("start_iterations"), r.get("iterations"), r.get("objective"), r.get("solve_time_s"), r.get("exit"), r.get("factorizations"), r.get("solves")])
    if a.shim:
        both = [(scheme, n, results) for _, scheme, n, results in rows
                if all(r.get("status") == "Solve_Succeeded" and r.get("factorizations") is not None
                       for r in results)]
        base = sum(kkt_work(scheme, n, results[0]) for scheme, n, results in both)
        ratios = [sum(kkt_work(scheme, n, results[i]) for scheme, n, results in both) / base
                  for i in range(len(alts))] if base else []
        lines.append("")
        lines.append(f"KKT work against the first column over the {len(both)} cases where every alternative converged: "
                     + ", ".join(f"{label} {x:.2f}" for (label, _), x in zip(alts, ratios)))
    text = "\n".join(lines) + "\n"
    with open(os.path.join(a.out, "option_scan.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
