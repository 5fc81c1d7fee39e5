#!/usr/bin/env python3
"""The negative curvature in a KKT matrix that Ipopt had to regularize.

Reads kkt_K.txt (written by tools/kkt/mumps_shim.c): Ipopt's augmented
system [W + Sigma, J'; J, 0] of a problem with only equality constraints
(colloc's collocation NLP). Computes the null space Z of J, the reduced
Hessian Z' (W + Sigma) Z and its negative eigenvalues, and for each
negative direction d = Z v which variables carry it (|d|^2 by variable
kind and muscle or joint, and by node) and which Hessian blocks give its
negative curvature d' W d.

    python3 tools/kkt/reduced_hessian.py kkt_18.txt --free 4218 --fixed 24 --per-node 42 \\
        --joints 3 --muscles iliopsoas,hamstrings,...

--free: the free variables (the NLP's variables less those fixed by equal
bounds, which Ipopt removes); --fixed: how many leading variables are fixed
(colloc's specified initial state: node 0's states); --per-node: variables
per node (states, then stimulations, then CE velocities). Needs numpy; the
dense algebra takes about a minute at the flagship's size.
"""

import argparse

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("kkt")
    ap.add_argument("--free", type=int, required=True)
    ap.add_argument("--fixed", type=int, default=0)
    ap.add_argument("--per-node", type=int, required=True)
    ap.add_argument("--joints", type=int, required=True)
    ap.add_argument("--muscles", required=True, help="comma-separated, in the problem's order")
    ap.add_argument("--directions", type=int, default=3)
    a = ap.parse_args()
    muscles = a.muscles.split(",")
    nj, nm = a.joints, len(muscles)
    kinds = (["angle"] * nj + ["velocity"] * nj + ["calcium"] * nm + ["ce_length"] * nm
             + ["stimulation"] * nm + ["ce_velocity"] * nm)
    who = (list(range(nj)) * 2 + list(range(nm)) * 4)
    if len(kinds) != a.per_node:
        raise SystemExit(f"--per-node {a.per_node} but joints and muscles give {len(kinds)}")

    def label(i):
        node, r = divmod(i + a.fixed, a.per_node)
        k = kinds[r]
        name = muscles[who[r]] if k in ("calcium", "ce_length", "stimulation", "ce_velocity") else f"joint {who[r]}"
        return node, k, name

    with open(a.kkt) as f:
        n, _, _ = map(int, f.readline().split())
        data = np.loadtxt(f, ndmin=2)
    rows, cols, vals = data[:, 0].astype(int) - 1, data[:, 1].astype(int) - 1, data[:, 2]
    K = np.zeros((n, n))
    np.add.at(K, (rows, cols), vals)
    K = K + K.T - np.diag(np.diag(K))
    nx = a.free
    m = n - nx
    W, J = K[:nx, :nx], K[nx:, :nx]
    ev = np.linalg.eigvalsh(K)
    print(f"KKT of order {n}: {(ev < 0).sum()} negative eigenvalues, {m} constraints")
    Q, _ = np.linalg.qr(J.T, mode="complete")
    Z = Q[:, m:]
    e, V = np.linalg.eigh(Z.T @ W @ Z)
    print(f"reduced Hessian of order {len(e)}: {(e < 0).sum()} negative eigenvalues; lowest {e[:4]}")
    for j in range(min(a.directions, int((e < 0).sum()))):
        d = Z @ V[:, j]
        share, nodes = {}, {}
        for i in range(nx):
            node, k, name = label(i)
            share[(k, name)] = share.get((k, name), 0.0) + d[i] ** 2
            nodes[node] = nodes.get(node, 0.0) + d[i] ** 2
        print(f"direction {j}: eigenvalue {e[j]:.3e}; |d|^2 by variable:")
        for (k, name), s in sorted(share.items(), key=lambda t: -t[1])[:8]:
            print(f"  {k:12s} {name:20s} {s:.3f}")
        top = sorted(nodes.items(), key=lambda t: -t[1])[:6]
        print("  nodes:", ", ".join(f"{nd} ({s:.3f})" for nd, s in top))
        blocks = {}
        big = np.nonzero(np.abs(d) > 1e-3 * np.abs(d).max())[0]
        for i in big:
            for k in np.nonzero(W[i])[0]:
                key = tuple(sorted((label(i)[1], label(k)[1])))
                blocks[key] = blocks.get(key, 0.0) + W[i, k] * d[i] * d[k]
        print("  d'Wd by block (most negative):",
              ", ".join(f"{b[0]}-{b[1]} {v:.2e}" for b, v in sorted(blocks.items(), key=lambda t: t[1])[:4]))


if __name__ == "__main__":
    main()
