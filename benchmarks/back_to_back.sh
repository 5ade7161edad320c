#!/usr/bin/env bash
# Speed of two checkouts back to back, interleaved, each benchmark run by its own tree's script:
#
#     git worktree add /tmp/before <commit>          # or any other checkout
#     bash benchmarks/back_to_back.sh /tmp/before . [rounds]
#
# One JSON line per benchmark record, tagged {"tree": "before" | "after", "round": k, "bench": ...,
# "line": <the benchmark's own JSON>}. Compare the trees' times as ratios within a round, and the
# rounds of one tree with each other for the noise. The interpreter is the one on PATH: install
# symcontrol's dependencies there (either tree's; PYTHONPATH picks the tree's own sources).
set -euo pipefail
before=$(cd "$1" && pwd); after=$(cd "$2" && pwd); rounds=${3:-2}
export SYMCONTROL_CACHE_DIR=${SYMCONTROL_CACHE_DIR:-$(mktemp -d)}
run() {  # tag tree round bench args...
  local tag=$1 tree=$2 round=$3 name=$4; shift 4
  PYTHONPATH="$tree/src" python "$tree/benchmarks/$name" "$@" 2>/dev/null | grep '^{' | \
    sed "s|^|{\"tree\": \"$tag\", \"round\": $round, \"bench\": \"$name\", \"line\": |; s|\$|}|" || true
}
for pair in "before $before" "after $after"; do       # warm both trees' kernel caches
  set -- $pair
  run "$1" "$2" 0 vehicle_scots.py --repeat 1 --skip-numpy >/dev/null
  run "$1" "$2" 0 missions.py --repeat 1 >/dev/null
done
for round in $(seq 1 "$rounds"); do
  for pair in "before $before" "after $after"; do
    set -- $pair
    run "$1" "$2" "$round" vehicle_scots.py --repeat 5 --skip-numpy
    run "$1" "$2" "$round" missions.py --repeat 3
    run "$1" "$2" "$round" aircraft.py
  done
done
