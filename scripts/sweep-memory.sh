#!/usr/bin/env bash
# Peak resident memory (VmHWM) of a large sweep some seconds after its
# start: `table --maps MAPS --planners greedy` into a fresh folder, stopped
# after SECONDS (docs/reliability.md, "Memory").
#   scripts/sweep-memory.sh [BINARY] [MAPS] [SECONDS]
set -euo pipefail
bin=${1:-target/release/wtln}
maps=${2:-1000000}
secs=${3:-20}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin" table --maps "$maps" --planners greedy --out "$out/big" >/dev/null 2>"$out/stderr" &
pid=$!
sleep "$secs"
if ! kill -0 "$pid" 2>/dev/null; then
  echo "the sweep ended before ${secs} s:"; cat "$out/stderr"; exit 1
fi
hwm_kb=$(awk '/^VmHWM/ {print $2}' "/proc/$pid/status")
rows=$(($(wc -l < "$out/big/episodes.csv") - 1))
kill "$pid"; wait "$pid" 2>/dev/null || true
echo "$bin --maps $maps: peak RSS $((hwm_kb / 1024)) MB after ${secs} s ($rows episodes done)"
