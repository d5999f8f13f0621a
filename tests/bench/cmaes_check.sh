#!/usr/bin/env bash
# Our CMA-ES against Debian's python3-cmaes (apt install python3-cmaes) on sphere, Rosenbrock
# and Rastrigin in 9 dimensions: the evaluations each of 10 seeds needs to reach the target
# (-1: not reached), and the medians over the seeds that reached it.
#   bash tests/bench/cmaes_check.sh [build/twinguard]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/twinguard}
if ! /usr/bin/python3 -c "import cmaes" 2> /dev/null; then
  echo "cmaes_check: python3-cmaes is not installed (apt install python3-cmaes); nothing to compare against" >&2
  exit 1
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for fn in sphere rosenbrock rastrigin; do
  ours=$("$bin" run tests/bench/cmaes_functions.lua --set fn=$fn --quiet --out "$out/$fn" | grep "^ours ")
  ref=$(/usr/bin/python3 tests/bench/cmaes_reference.py $fn)
  /usr/bin/python3 - "$ours" "$ref" << 'PY'
import statistics, sys
rows = [line.split() for line in sys.argv[1:]]
med = {}
for r in rows:
    counts = [int(c) for c in r[2:]]
    ok = [c for c in counts if c > 0]
    med[r[0]] = statistics.median(ok) if ok else float("nan")
    print("%-9s %-10s reached %2d/%d, median %7.0f evaluations  (%s)" % (r[0], r[1], len(ok), len(counts), med[r[0]], " ".join(r[2:])))
print("%-9s %-10s ours / reference: %.2f" % ("", rows[0][1], med["ours"] / med["reference"]))
PY
done
