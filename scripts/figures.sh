#!/usr/bin/env bash
# Regenerates what README.md shows: the paper's figures of one seeded paper-scenario run
# (docs/fig*.png), the comparison of every strategy × planner on the same seeds
# (docs/compare.json, docs/compare.md) and its capture-iteration histograms
# (docs/eval_capture_iterations.png).
#
#   scripts/figures.sh                 # seed 0, 1000 hunts per method
#   SEED=3 EPISODES=200 scripts/figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
SEED="${SEED:-0}"
EPISODES="${EPISODES:-1000}"
cargo build --release --bin swarm
S=target/release/swarm
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p docs

# One run of the paper's experiment (Table 1 start positions), recorded, checked, drawn.
"$S" sim --scenario paper --seed "$SEED" --record "$tmp/paper.mcap"
"$S" replay "$tmp/paper.mcap" --verify
"$S" plot "$tmp/paper.mcap" --out "$tmp/figs" > /dev/null
cp "$tmp"/figs/fig*.png docs/

# The comparison table and its histograms.
"$S" eval --compare --episodes "$EPISODES" --seed "$SEED" --json > docs/compare.json
"$S" plot --eval docs/compare.json --out "$tmp/eval" > /dev/null
cp "$tmp/eval/eval_capture_iterations.png" "$tmp/eval/compare.md" docs/
echo "docs/ regenerated (seed $SEED, $EPISODES hunts per method); paste docs/compare.md into README.md"
