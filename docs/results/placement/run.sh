#!/usr/bin/env bash
# Base placement results (docs/results/placement/README.md): rerun from the repository root.
# Each folder resumes from its evaluations.csv, so a rerun with the same arguments evaluates nothing.
set -euo pipefail
out=docs/results/placement
common=(--x -0.8 -0.3 --y -0.3 0.3 --time-limit 1500 --workers 2 --seed 0)
nice -n 5 armtable place-base obj1 "${common[@]}" --method gm --budget 60 --out "$out/obj1_gm"
nice -n 5 armtable place-base obj6 "${common[@]}" --method gm --budget 60 --out "$out/obj6_gm"
nice -n 5 armtable place-base obj1 "${common[@]}" --method dm --budget 40 --out "$out/obj1_dm"
# obj6's best base above lies on the region's edge (y = 0.3): the same search over a wider y range.
nice -n 5 armtable place-base obj6 --x -0.8 -0.3 --y -0.3 0.6 --time-limit 1500 --workers 2 --seed 0 \
    --method gm --budget 40 --out "$out/obj6_gm_wide"
