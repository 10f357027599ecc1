#!/usr/bin/env bash
# The channel study on buildings, results/team/comms-floorplans/: teams of
# three deployed at the depot of the first 10 floor plans of
# scenarios/floorplans.toml, where walls cut links for real. Every
# coordinated planner (Dec-MCTS, sequential greedy, coordinated frontier)
# and independent MCTS, under the perfect channel, the ideal radio, a
# 10 m radio that walls block, and a 5 m one that walls block with half
# the beacons lost and two periods of latency. One sweep, so that every
# row is paired on the same plans; it resumes where it stopped: run the
# script again to go on. Extra arguments go to `table` (e.g. --threads 1);
# MAPS=1 OUT=/tmp/trial makes a trial run, and WTLN=path/to/wtln runs that
# binary instead of building.
set -euo pipefail
cd "$(dirname "$0")/.."
channels=("" "@radio" "@range_m=10:line_of_sight=true" "@range_m=5:line_of_sight=true:loss=0.5:latency_periods=2")
rows=()
for planner in dec_mcts greedy frontier mcts; do
    for c in "${channels[@]}"; do
        rows+=("$planner$c")
    done
done
${WTLN:-cargo run --release --quiet --} table --scenario scenarios/floorplans.toml \
    --robots 3 --maps "${MAPS:-10}" --planners "$(IFS=,; echo "${rows[*]}")" \
    --out "${OUT:-results/team/comms-floorplans}" "$@"
