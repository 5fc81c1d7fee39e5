#!/usr/bin/env bash
# Regenerates docs/convergence.md's convergence matrix and its mesh-study
# figures: every shipped problem, both schemes, 26 to 401 nodes, each mesh
# warm-started from the next coarser one and cold (`--cold`).
#
#     bash tools/convergence.sh [PROBLEM.json...]   # default: problems/*.json
#
# Writes colloc-out/convergence/<problem>/ (mesh_study.csv, .md, the figure,
# every run) and prints the matrix (tools/convergence_matrix.py); copies the
# flagship's and knee_small's figures into docs/figures/mesh-study/. Iteration
# counts do not depend on the machine's load; the wall times in the CSVs do.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

cargo build --release
colloc=target/release/colloc
out=colloc-out/convergence
problems=("$@")
[[ ${#problems[@]} -gt 0 ]] || problems=(problems/*.json)
mkdir -p "$out"
dirs=()
for p in "${problems[@]}"; do
    stem=$(basename "$p" .json)
    "$colloc" bench "$p" --study mesh --cold -q --out "$out/$stem" > "$out-$stem.log" 2>&1 || true
    dirs+=("$out/$stem")
done
python3 tools/convergence_matrix.py "${dirs[@]}"
mkdir -p docs/figures/mesh-study
for stem in davy_audu_1987 knee_small; do
    for ext in png svg; do
        if [[ -f "$out/$stem/mesh_study.$ext" ]]; then
            cp "$out/$stem/mesh_study.$ext" "docs/figures/mesh-study/$stem.$ext"
        fi
    done
done
