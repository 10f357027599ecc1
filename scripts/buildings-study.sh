#!/usr/bin/env bash
# The buildings study, results/buildings/: every planner, with teams of 1, 3
# and 8 started at a depot, on the three nav2 maps (10 seeded draws of the
# starts and targets each) and on the 100 generated floor plans of
# scenarios/floorplans.toml. tb3_sandbox, a 4 m arena, holds no eight robots
# 1.5 m apart: it is swept with teams of 1 and 3. Each family is a sweep of
# its own folder, which resumes where it stopped: run the script again to go
# on. Extra arguments go to every `table` (e.g. --threads 1).
set -euo pipefail
cd "$(dirname "$0")/.."
planners=greedy,mcts,frontier,learned,learned_paper,dec_mcts
sweep_map() { # MAP TEAMS [ARGS]
    local map=$1 teams=$2
    shift 2
    cargo run --release --quiet -- table --map "scenarios/maps/ros/$map.yaml" \
        --robots "$teams" --planners "$planners" --out "results/buildings/$map" "$@"
}
sweep_map depot 1,3,8 "$@"
sweep_map tb3_sandbox 1,3 "$@"
sweep_map warehouse 1,3,8 "$@"
# The 1,800 floor-plan episodes run as ten shards, each a folder that
# finishes with its own record of runs, then merged.
shards=results/buildings/floorplans-shards
for k in $(seq 1 10); do
    cargo run --release --quiet -- table --scenario scenarios/floorplans.toml \
        --robots 1,3,8 --planners "$planners" --shard "$k/10" --out "$shards/$k" "$@"
done
cargo run --release --quiet -- merge $(seq -f "$shards/%g" 1 10) --out results/buildings/floorplans
