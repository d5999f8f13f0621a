#!/usr/bin/env bash
# The full chain on a GPU machine (docs/benchmarks.md, "Full chain"): the default coexistence
# episode headless (as tests/bench/full_chain.sh runs it: no video, no comparison episode, no
# screenshots) with the perception cameras rendered by the GL through the machine's EGL device,
# and the same with the CPU rasterizer on that machine's processor for comparison; dynamic and
# kinematic mode, 3 runs each, the run's own real-time factor and stage table (median run); the
# GL dynamic episode pinned to one core; then a batch of 8 whole-chain episodes on 1 and 4 worker
# threads, each with its own EGL context. Prints one table and keeps each run's metrics.json.
#
# Made for a machine without the project's packages: run tests/bench/gpu_bundle.sh here first
# (it packs build/twinguard and its libraries into .devbundle/), carry .devbundle, and run from
# the repository root there:
#
#   bash tests/bench/gpu_episode.sh    # the table and the machine under $OUT (or /tmp/twinguard-gpu)
#
# The figures are the GPU machine's (its processor runs everything but the GL's rendering), so
# they compare only with each other, not with a figure of another machine.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
out=${OUT:-/tmp/twinguard-gpu}  # five files: what a lent machine's $OUT brings back (at most 8)
runs=$(mktemp -d /tmp/twinguard-gpu-runs.XXXXXX)  # every run's folder
mkdir -p "$out"
bundle=$here/.devbundle/twinguard.tar.gz
if [ ! -f "$bundle" ]; then
  echo "gpu_episode.sh: no $bundle (run tests/bench/gpu_bundle.sh where the project is built, and carry .devbundle)" >&2
  exit 1
fi
B=$(mktemp -d /tmp/twinguard-bin.XXXXXX)
tar -C "$B" -xzf "$bundle"
# The NVIDIA EGL vendor library, wherever the driver put its glvnd file.
for f in /usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json /usr/share/glvnd/egl_vendor.d/10_nvidia.json \
         /etc/glvnd/egl_vendor.d/10_nvidia.json; do
  if [ -f "$f" ]; then export __EGL_VENDOR_LIBRARY_FILENAMES=$f; break; fi
done
libpath=$B/lib
for d in /usr/local/nvidia/lib64 /usr/local/nvidia/lib /usr/lib/x86_64-linux-gnu /usr/lib64; do
  [ -d "$d" ] && libpath=$libpath:$d
done
export TWINGUARD_ROOT=$here
tg_cmd=("$B/lib/ld-linux-x86-64.so.2" --library-path "$libpath" "$B/twinguard")  # a command (taskset runs it too)
tg() { "${tg_cmd[@]}" "$@"; }

{
  echo "commit (bundle): $(cat "$B/commit")"
  echo "EGL vendor file: ${__EGL_VENDOR_LIBRARY_FILENAMES:-none found}"
  (nvidia-smi -L 2>&1 || echo "nvidia-smi: not available") | head -4
  echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-), $(nproc) cores"
} | tee "$out/machine.txt"
if ! tg --version > "$out/version.txt" 2>&1; then
  echo "gpu_episode.sh: the bundled twinguard does not start here:" >&2
  cat "$out/version.txt" >&2
  exit 1
fi
cat "$out/version.txt"
if grep -q "renderer: llvmpipe\|renderer: softpipe\|renderer: none" "$out/version.txt"; then
  echo "gpu_episode.sh: warning: the GL is a software renderer here; the 'gl' rows are not a GPU figure" >&2
fi

common=(--set video=false --set compare=false --set screens=0)
summary() {  # metrics.json -> "rtf sense perceive volumes act"
  python3 "$here/tests/bench/episode_row.py" "$1"
}
episode() {  # backend (gl/cpu), mode, pin (""/one), k -> a summary row, or nothing on failure
  local backend=$1 mode=$2 pin=$3 k=$4 dir
  dir=$runs/run_${backend}_${mode}${pin:+_one}_$k
  mkdir -p "$dir"
  local cmd=("${tg_cmd[@]}" run "$here/scenes/coexistence.lua" "${common[@]}" --set mode="$mode" --out "$dir")
  if [ "$pin" = one ]; then
    if ! command -v taskset > /dev/null; then echo "no taskset" > "$dir/log"; return 1; fi
    cmd=(taskset -c 0 "${cmd[@]}")
  fi
  if ! TWINGUARD_DEPTH_RENDERER=$backend "${cmd[@]}" > "$dir/log" 2>&1; then
    echo "gpu_episode.sh: $backend $mode${pin:+ one core} run $k failed:" >&2
    tail -5 "$dir/log" >&2
    return 1
  fi
  summary "$dir/metrics.json"
}

table=$out/gpu_summary.txt
echo "columns of the median run: real-time factor, sense, perceive, volumes (ms per frame set), act (ms per step)" | tee "$table"
for spec in "gl dynamic" "cpu dynamic" "gl kinematic" "cpu kinematic" "gl dynamic one"; do
  read -r backend mode pin <<< "$spec"
  rows=()
  for k in 1 2 3; do
    row=$(episode "$backend" "$mode" "${pin:-}" "$k") && rows+=("$row")
  done
  if [ ${#rows[@]} -eq 0 ]; then
    printf '%-32s every run failed\n' "$backend, $mode${pin:+, one core}" | tee -a "$table"
    continue
  fi
  med=$(printf '%s\n' "${rows[@]}" | sort -n -k1 | sed -n "$(( (${#rows[@]} + 1) / 2 ))p")
  printf '%-32s runs: %s| median run: %s\n' "$backend, $mode${pin:+, one core}" \
    "$(printf '%s\n' "${rows[@]}" | cut -d' ' -f1 | tr '\n' ' ')" "$med" | tee -a "$table"
done

# A batch of 8 whole-chain episodes of 12 s (a sweep of kp_a) on 1 and on 4 worker threads, GL.
for threads in 1 4; do
  dir=$runs/batch_$threads
  start=$EPOCHREALTIME
  if TWINGUARD_DEPTH_RENDERER=gl tg sweep "$here/scenes/coexistence.lua" --grid kp_a=0.1:0.8:8 --set duration=12 \
       --threads "$threads" --out "$dir" > "$dir.log" 2>&1; then
    end=$EPOCHREALTIME
    printf 'batch of 8 x 12 s, gl, %d thread(s): %s s\n' "$threads" "$(python3 -c "print('%.1f' % ($end - $start))")" |
      tee -a "$table"
  else
    echo "batch on $threads thread(s) failed: $(tail -3 "$dir.log")" | tee -a "$table"
  fi
done
# What comes back: the table, the machine, and the median dynamic runs' metrics.
for backend in gl cpu; do
  f=$runs/run_${backend}_dynamic_2/metrics.json
  if [ -f "$f" ]; then cp "$f" "$out/metrics_${backend}_dynamic_2.json"; fi
done
echo "gpu_episode.sh: the table in $table; every run's folder under $runs"
exit 0
