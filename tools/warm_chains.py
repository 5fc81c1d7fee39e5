#!/usr/bin/env python3
"""The warm starts of docs/convergence.md's "The multipliers' step": for the
first four problems of the convergence matrix and both schemes, the warm
chain 26 -> 51 -> 101 -> 201 -> 401 nodes (26 cold, each finer mesh
warm-started from the one before) and 101 (cold) -> 201 -> 401: 48 warm
starts. Prints each cell's iterations, the total, and how many of the 32
chain cells took fewer iterations than the same mesh's cold solve (every
stage of it counted).

    python3 tools/warm_chains.py [TAG] [NAME=VALUE ...]

NAME=VALUE are Ipopt options for the warm-started solves only (`colloc run
... --warm-start PREVIOUS/solution.json --ipopt NAME=VALUE`), e.g.
`primal alpha_for_y=primal` gives colloc's warm starts before 2026-12-24.
Runs `target/release/colloc` (build it first) from the repository root,
two at a time; writes colloc-out/warm-chains/TAG/ and the cold solves to
colloc-out/warm-chains/cold/ (kept, reused by later calls). Iteration counts
do not depend on the machine's load.
"""
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "colloc")
OUT = os.path.join(ROOT, "colloc-out", "warm-chains")
PROBLEMS = {
    "flagship": "problems/davy_audu_1987.json",
    "low_knee_damping": "problems/davy_audu_1987_low_knee_damping.json",
    "knee_small": "problems/knee_small.json",
    "gait10dof18musc": "problems/gait10dof18musc_subject01_right_swing.json",
}
SCHEMES = ("trapezoidal", "hermite-simpson")
CHAIN = (51, 101, 201, 401)


def run(problem, scheme, nodes, out, warm=None, options=()):
    """The solve's iterations (with its start stage's) and status."""
    if not os.path.exists(os.path.join(out, "solution.json")):
        cmd = [BIN, "run", PROBLEMS[problem], "--scheme", scheme,
               "--nodes", str(nodes), "-q", "--out", out]
        if warm:
            cmd += ["--warm-start", os.path.join(warm, "solution.json")]
        for o in options:
            cmd += ["--ipopt", o]
        subprocess.run(cmd, cwd=ROOT, capture_output=True, check=False)
    with open(os.path.join(out, "solution.json")) as f:
        d = json.load(f)
    stage = (d.get("ipopt") or {}).get("start_stage") or {}
    return d["iterations"] + (stage.get("iterations") or 0), d["status"]


def cold(problem, scheme, nodes):
    out = os.path.join(OUT, "cold", f"{problem}-{scheme}-{nodes}")
    return out, run(problem, scheme, nodes, out)


def job(args):
    problem, scheme, tag, options = args
    cells = []
    for first, meshes in ((26, CHAIN), (101, CHAIN[2:])):
        previous, _ = cold(problem, scheme, first)
        for n in meshes:
            out = os.path.join(OUT, tag, f"{problem}-{scheme}-{n}-from-{first}")
            it, status = run(problem, scheme, n, out, previous, options)
            _, (cold_it, _) = cold(problem, scheme, n)
            cells.append((first, n, it, status, cold_it))
            previous = out
    return problem, scheme, cells


def main():
    tag = sys.argv[1] if len(sys.argv) > 1 else "default"
    options = sys.argv[2:]
    if not os.path.exists(BIN):
        sys.exit(f"no {BIN}: run `cargo build --release` first")
    jobs = [(p, s, tag, options) for p in PROBLEMS for s in SCHEMES]
    with ThreadPoolExecutor(2) as ex:
        rows = list(ex.map(job, jobs))
    total = cheaper = chain_cells = 0
    print(f"warm chains {tag} {' '.join(options)}")
    for problem, scheme, cells in rows:
        line = []
        for first, n, it, status, cold_it in cells:
            total += it
            mark = "" if status == "solved" else f" ({status})"
            if first == 26:
                chain_cells += 1
                cheaper += it < cold_it
                line.append(f"{n}: {it}/{cold_it}{mark}")
            else:
                line.append(f"{n} from cold 101: {it}{mark}")
        print(f"  {problem} {scheme}: " + ", ".join(line))
    print(f"total {total} iterations over {sum(len(c) for _, _, c in rows)} warm starts; "
          f"{cheaper} of {chain_cells} chain cells cheaper than cold (warm/cold above)")


if __name__ == "__main__":
    main()
