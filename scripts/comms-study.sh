#!/usr/bin/env bash
# The channel study, results/team/comms/: teams of three on the paper's
# maps (30 per obstacle count), every coordinated planner (Dec-MCTS, sequential greedy,
# coordinated frontier) and independent MCTS, under the perfect channel
# and under the radio at every combination of range (∞, 10 m, 5 m), line
# of sight (off, on), loss (0, 0.5, 0.9) and latency (0, 2 decision
# periods). One sweep, so that every row is paired on the same maps; it
# resumes where it stopped: run the script again to go on. Extra
# arguments go to `table` (e.g. --threads 1); MAPS=2 OUT=/tmp/trial makes
# a trial run, and WTLN=path/to/wtln runs that binary instead of building.
set -euo pipefail
cd "$(dirname "$0")/.."
channels=()
for range in inf 10 5; do
    for los in false true; do
        for loss in 0 0.5 0.9; do
            for latency in 0 2; do
                c=()
                [[ $range != inf ]] && c+=("range_m=$range")
                [[ $los == true ]] && c+=("line_of_sight=true")
                [[ $loss != 0 ]] && c+=("loss=$loss")
                [[ $latency != 0 ]] && c+=("latency_periods=$latency")
                if ((${#c[@]} == 0)); then
                    channels+=(radio)
                else
                    channels+=("$(IFS=:; echo "${c[*]}")")
                fi
            done
        done
    done
done
rows=()
for planner in dec_mcts greedy frontier mcts; do
    rows+=("$planner")
    for c in "${channels[@]}"; do
        rows+=("$planner@$c")
    done
done
${WTLN:-cargo run --release --quiet --} table --robots 3 --maps "${MAPS:-30}" \
    --planners "$(IFS=,; echo "${rows[*]}")" --out "${OUT:-results/team/comms}" "$@"
