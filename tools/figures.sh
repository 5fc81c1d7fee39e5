#!/usr/bin/env bash
# Regenerates docs/results.md's bench table (colloc-out/bench/bench.md) and the
# figures in docs/figures/ from the flagship problem:
#
#     bash tools/figures.sh            # ipopt (both schemes) and static, 26-201 nodes
#     CG=1 bash tools/figures.sh       # also cg at 101 nodes (about 5 minutes alone; limit 1800 s)
#
# Run from the repository root on an otherwise idle machine: the table's
# wall times are medians of three solves each.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

cargo build --release
colloc=(cargo run --release --quiet --)
problem=problems/davy_audu_1987.json
bench=colloc-out/bench
figures=docs/figures

"${colloc[@]}" bench "$problem" --solvers ipopt,static \
    --schemes trapezoidal,hermite-simpson --nodes 26,51,101,201 \
    --repeats 3 --out "$bench" -q || true
# The four main figures: the dynamic solution (trapezoidal, 101 nodes, the
# problem file's settings) against static optimization on the same grid.
"${colloc[@]}" plot "$bench/runs/static-101" "$bench/runs/ipopt-trapezoidal-101" --out "$figures"
# Convergence histories and mesh convergence of the bench.
"${colloc[@]}" plot "$bench" --out "$figures"

if [[ "${CG:-0}" == 1 ]]; then
    # Alone: its wall time is the limit, its iterations what fits in it.
    "${colloc[@]}" bench "$problem" --solvers cg --nodes 101 \
        --cg-time-limit 1800 --out colloc-out/bench-cg -q || true
    # The force distance to the bench's reference (RMS over the muscles of
    # the table's per-muscle RMS differences).
    "${colloc[@]}" compare "$bench/runs/ipopt-hermite-simpson-201/solution.json" \
        colloc-out/bench-cg/runs/cg-101/solution.json
    # ipopt against cg, and cg's convergence.
    "${colloc[@]}" plot "$bench/runs/ipopt-trapezoidal-101" colloc-out/bench-cg/runs/cg-101 \
        --out "$figures/cg"
    "${colloc[@]}" plot colloc-out/bench-cg --out "$figures/cg"
    rm -f "$figures/cg/mesh.svg" "$figures/cg/mesh.png"  # one mesh: nothing to show
fi
