#!/usr/bin/env bash
# The coexistence scenario's acceptance over seeded variants: for seeds 1..N (default 20) the
# worker comes from the front, the left or diagonally (in turn), at 0.85 to 1.8 m/s set (the
# seeded jitter moves it by up to +-50 %: the measured peak is printed beside it), with the
# seeded jitter of start, stand and reach points and times. Prints one row per run and
# the verdict: no contact while the robot moved (ISO/TS 15066; a hand reaching into a stopped
# arm is a contact with a stopped robot, counted and shown, not a failure of separation
# monitoring), the left flange returns to its trajectory, no joint or speed limit is exceeded.
#   bash scripts/coexistence_variants.sh [BUILD_DIR] [N] [extra --set options...]
set -euo pipefail
build=${1:-build}
n=${2:-20}
shift $(( $# > 2 ? 2 : $# )) || true
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
paths=(front left diagonal)
fail=0
printf '| seed | path | speed set (m/s) | worker peak speed (m/s) | min true (cm) | contacts: moving / stopped | min perceived (cm) | perceived - true, max (cm) | perception | avoiding (s) | activations | stopped (s) | return (s) | limits (largest joint speed / limit) | RTF |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'
for ((seed = 1; seed <= n; ++seed)); do
  path=${paths[$(( seed % 3 ))]}
  speed=$(awk -v s="$seed" 'BEGIN { printf "%.2f", 0.8 + 0.05 * s }')
  "$build/twinguard" run scenes/coexistence.lua --seed "$seed" --quiet --out "$out/$seed" \
    --set path="$path" --set human_speed="$speed" --set jitter=1 --set compare=false --set video=false \
    --set screens=0 --set log_every=50 "$@" > "$out/$seed.log" 2>&1 || { echo "seed $seed: run failed"; cat "$out/$seed.log"; fail=1; continue; }
  python3 - "$out/$seed/metrics.json" "$seed" "$path" "$speed" <<'PY' || fail=1
import json, math, sys
m = json.load(open(sys.argv[1]))["metrics"]
ok = m["contacts_while_moving"] == 0 and m["limits_ok"] and isinstance(m["return_time_s"], (int, float)) \
     and m["return_time_s"] is not None and m["return_time_s"] < 5.0
ex = m.get("perception_excess_max_m")
print("| %s | %s | %s | %.2f | %.1f | %d / %d | %.1f | %s | %s | %.1f | %d | %.1f | %s | %s (%.2f) | %.2f |%s" % (
    sys.argv[2], sys.argv[3], sys.argv[4], m["worker_peak_speed_mps"], 100 * m["min_true_distance_m"],
    m["contacts_while_moving"], m["contacts_while_stopped"],
    100 * m["min_perceived_distance_m"],
    "%.1f" % (100 * ex) if ex is not None else "-", "conservative" if m["perception_conservative"] else "NOT conservative",
    m["avoidance_time_s"], m["recurrence"], m.get("time_stopped_s", 0.0),
    "%.1f" % m["return_time_s"] if m["return_time_s"] is not None else "never",
    "kept" if m["limits_ok"] else "EXCEEDED", m["max_joint_speed_ratio"], m["real_time_factor"], "" if ok else " FAIL"))
sys.exit(0 if ok else 1)
PY
done
if [ "$fail" -ne 0 ]; then echo "coexistence variants: acceptance NOT met"; exit 1; fi
echo "coexistence variants: all $n runs met the acceptance"
