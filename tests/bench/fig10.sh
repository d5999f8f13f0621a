#!/usr/bin/env bash
# The paper's Fig. 10 for our implementation: cluster-to-volume time (hull + Algorithm 1)
# against the number of points in a cluster and against the number of objects.
#   bash tests/bench/fig10.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, docs/figures)
set -euo pipefail
build=${1:-build}
out=${2:-docs/figures}
mkdir -p "$out"
raw=$(mktemp)
"$build/tests/bench/geometry_bench" --benchmark_filter='BM_Algorithm1_(Points|Objects)' \
  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  --benchmark_out="$raw" --benchmark_out_format=csv > /dev/null 2> "$raw.log" || { cat "$raw.log" >&2; exit 1; }
# Rows like "BM_Algorithm1_Points/1000_median",iterations,real_time,cpu_time,time_unit,...
extract() {
  echo "$2,time_us"
  grep "\"BM_Algorithm1_$1/[0-9]*_median\"" "$raw" | awk -F, '{
    split($1, a, "/"); n = a[2]; sub(/_median"/, "", n);
    t = $4; unit = $5;
    if (unit == "ns") t = t / 1000; else if (unit == "ms") t = t * 1000;
    printf "%d,%.3f\n", n, t }'
}
extract Points points > "$out/fig10_points.csv"
extract Objects objects > "$out/fig10_objects.csv"
rm -f "$raw" "$raw.log"
"$build/twinguard" plot "$out/fig10_points.csv" --x points --y time_us --markers \
  --title "Cluster to volume (hull + Algorithm 1), one object" --xlabel "points in the cluster" \
  --ylabel "time (us, median)" --out "$out/fig10_points.png"
"$build/twinguard" plot "$out/fig10_objects.csv" --x objects --y time_us --markers \
  --title "Cluster to volume, objects of 1000 points each" --xlabel "objects" \
  --ylabel "time (us, median)" --out "$out/fig10_objects.png"
cat "$out/fig10_points.csv" "$out/fig10_objects.csv"
