#!/usr/bin/env bash
# The full chain's speed (docs/benchmarks.md, "Full chain"): the coexistence episode headless
# (three noisy 320 x 240 cameras at 30 Hz, perception, 1 kHz control, physics; no video, no
# comparison episode, no screenshots), its real-time factor and stage table as the run reports
# them, median of 3, in dynamic and kinematic mode, on the whole machine and pinned to one core;
# then a batch of 8 whole-chain episodes (a sweep of kp_a) on one worker thread and on two.
# Runs that are compared alternate, so that a machine whose speed drifts slows both alike.
#
#   bash tests/bench/full_chain.sh [BINARY] [BASELINE_BINARY]
#
# BINARY defaults to build/twinguard. With BASELINE_BINARY (TREE/build/twinguard of an earlier
# commit, e.g. a git worktree), the same episodes run with it too, from its own tree's scene.
# Needs an idle machine.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${1:-$here/build/twinguard}
base=${2:-}
out=$(mktemp -d /tmp/twinguard-bench.XXXXXX)
# Each binary runs its own tree's scene (BINARY is TREE/build/twinguard).
scene_of() { echo "$(cd "$(dirname "$1")/.." && pwd)/scenes/coexistence.lua"; }
common=(--set video=false --set compare=false --set screens=0)

rtf() {  # binary, pin (""/"one"), mode -> prints "rtf sense perceive volumes act" of one run
  local b=$1 pin=$2 mode=$3 dir
  dir=$(mktemp -d "$out/run.XXXXXX")
  local cmd=("$b" run "$(scene_of "$b")" "${common[@]}" --set mode="$mode" --out "$dir")
  if [ "$pin" = one ]; then cmd=(taskset -c 0 "${cmd[@]}"); fi
  if ! "${cmd[@]}" > "$dir/log" 2>&1; then
    echo "full_chain.sh: $b ($mode${pin:+, one core}) failed:" >&2
    tail -5 "$dir/log" >&2
    return 1
  fi
  python3 "$here/tests/bench/episode_row.py" "$dir/metrics.json"
}

show() {  # label, rows (one per run) -> the runs' factors and the median run
  local label=$1
  shift
  local med
  med=$(printf '%s\n' "$@" | sort -n -k1 | sed -n "$(( ($# + 1) / 2 ))p")
  printf '%-44s runs: %s | median run: %s\n' "$label" "$(printf '%s\n' "$@" | cut -d' ' -f1 | tr '\n' ' ')" "$med"
}

# The new and the baseline binary run in turns (new, baseline, new, ...), so that a machine
# whose speed drifts (a shared host) slows both alike.
echo "columns of the median run: real-time factor, sense, perceive, volumes (ms per frame set), act (ms per step)"
for mode in dynamic kinematic; do
  for pin in "" one; do
    label="$mode${pin:+, one core (taskset -c 0)}"
    new_rows=() base_rows=()
    for k in 1 2 3; do
      row=$(rtf "$bin" "$pin" "$mode") || exit 1
      new_rows+=("$row")
      if [ -n "$base" ]; then
        row=$(rtf "$base" "$pin" "$mode") || exit 1
        base_rows+=("$row")
      fi
    done
    show "new: $label" "${new_rows[@]}"
    if [ -n "$base" ]; then show "baseline: $label" "${base_rows[@]}"; fi
  done
done

# A batch of whole-chain episodes: 8 values of kp_a, 12 s each, on one worker thread and on two
# in turns (1, 2, 1, 2, 1, 2); the speed-up is the median of the three pairs' ratios.
# A sweep that fails, or any of whose episodes fails, is not a time: the script stops (batch runs
# in a command substitution, where set -e does not reach, hence the explicit exits).
batch() {  # binary, threads -> seconds
  local t0 t1 failures
  t0=$(date +%s.%N)
  if ! "$1" sweep "$(scene_of "$1")" --grid kp_a=0.1:0.8:8 --threads "$2" --set duration=12 --quiet --out "$out/sweep$2" \
      > "$out/sweep$2.log" 2>&1; then
    echo "full_chain.sh: the sweep on $2 thread(s) failed:" >&2
    tail -5 "$out/sweep$2.log" >&2
    return 1
  fi
  t1=$(date +%s.%N)
  failures=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["failures"])' "$out/sweep$2/summary.json")
  if [ "$failures" != 0 ]; then
    echo "full_chain.sh: $failures of the sweep's episodes failed on $2 thread(s) (see $out/sweep$2/sweep.csv)" >&2
    return 1
  fi
  rm -rf "$out/sweep$2" "$out/sweep$2.log"
  echo "$t1 - $t0" | bc
}
ones=() twos=() ratios=()
for k in 1 2 3; do
  a=$(batch "$bin" 1) || exit 1
  b=$(batch "$bin" 2) || exit 1
  ones+=("$a")
  twos+=("$b")
  ratios+=("$(echo "scale=3; $a / $b" | bc)")
done
med() { printf '%s\n' "$@" | sort -n | sed -n 2p; }
one_dp() { for x in "$@"; do printf '%.1f ' "$x"; done; }
two_dp() { for x in "$@"; do printf '%.2f ' "$x"; done; }
printf 'batch of 8 episodes (12 s each): 1 thread %.1f s (runs %s), 2 threads %.1f s (runs %s); speed-up %.2f (median of the pairs %s)\n' \
  "$(med "${ones[@]}")" "$(one_dp "${ones[@]}")" "$(med "${twos[@]}")" "$(one_dp "${twos[@]}")" "$(med "${ratios[@]}")" "$(two_dp "${ratios[@]}")"
rm -rf "$out"
