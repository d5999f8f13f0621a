#!/usr/bin/env bash
# The MPI path's cost (docs/scale-out.md): the GA on episodes that take microseconds
# (tests/bench/tiny_episode.lua), so that the wall time is the dispatch. First in-process on
# one thread, then `mpirun -np N` with 1..MAX worker ranks of one thread each (oversubscribed
# past the machine's cores). Each is run for 1 and for GENERATIONS generations: the difference
# of the wall times over the difference of the episodes is the time per episode, start-up
# (MPI, loading the scene on every rank) left out; the start-up is printed beside it.
#   bash tests/bench/mpi_dispatch.sh [MAX_WORKER_RANKS] [POPULATION] [GENERATIONS]
set -euo pipefail
cd "$(dirname "$0")/../.."
max=${1:-8}
pop=${2:-500}
gens=${3:-4}
bin=${TWINGUARD:-build/twinguard}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
args="optimize tests/bench/tiny_episode.lua --population $pop --seed 1 --threads 1 --quiet"
# One run: "WALL_S EPISODES".
once() {  # generations, command...
  local g=$1
  shift
  local t0 t1
  t0=$(date +%s.%N)
  "$@" --generations "$g" --out "$out/run" > "$out/log" 2>&1 || { cat "$out/log" >&2; exit 1; }
  t1=$(date +%s.%N)
  echo "$(python3 -c "print($t1 - $t0)") $(tail -n 1 "$out/run/ga.csv" | cut -d, -f2)"
  rm -rf "$out/run"
}
measure() {  # label, command...
  local label=$1
  shift
  read -r w1 n1 <<< "$(once 1 "$@")"
  read -r w2 n2 <<< "$(once "$gens" "$@")"
  python3 -c "
import sys
w1, n1, w2, n2 = $w1, $n1, $w2, $n2
per = (w2 - w1) / (n2 - n1)
print(f'{sys.argv[1]:<30} {1e3 * per:7.3f} ms/episode  {1 / per:8.0f} episodes/s  start-up and first generation {w1:5.2f} s')" "$label"
}
echo "twinguard GA, population $pop, $gens generations against 1, on tiny episodes; $(nproc) cores"
measure "threads 1 (no MPI)" "$bin" $args
for k in $(seq 1 "$max"); do
  measure "mpirun -np $((k + 1)) ($k worker rank(s))" mpirun --oversubscribe -np $((k + 1)) "$bin" $args
done
