#!/usr/bin/env bash
# GA against CMA-ES at equal evaluation budgets on a scene's tunable parameters (default: the
# paper's 9 on step_pole): SEEDS runs of each method, then per evaluation count the median and
# interquartile band of the best fitness so far, in OUT/compare.csv and OUT/compare.png.
#   bash scripts/compare_optimizers.sh [OUT] [SEEDS] [POPULATION] [GENERATIONS] [SCENE]
# GENERATIONS is optimize's --generations: the generations after the first batch, so each run
# evaluates GENERATIONS + 1 batches (CMA-ES: POPULATION x (GENERATIONS + 1) episodes).
# GA_GENERATIONS (default GENERATIONS) lets the GA, which evaluates only the individuals that
# crossover or mutation changed, run long enough to spend the same budget; THREADS (default 2);
# METHODS (default "ga cmaes") runs only those, keeping the other's runs already in OUT.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/compare}
seeds=${2:-10}
pop=${3:-16}
gens=${4:-12}
scene=${5:-scenes/step_pole.lua}
bin=${TWINGUARD:-build/twinguard}
ga_gens=${GA_GENERATIONS:-$gens}
threads=${THREADS:-2}
mkdir -p "$out"
for method in ${METHODS:-ga cmaes}; do
  g=$gens
  [ "$method" = ga ] && g=$ga_gens
  for seed in $(seq 1 "$seeds"); do
    "$bin" optimize "$scene" --method $method --population "$pop" --generations "$g" --seed "$seed" --threads "$threads" \
      --quiet --out "$out/$method-$seed" > "$out/$method-$seed.log" 2>&1
  done
done
python3 - "$out" "$seeds" "$pop" "$gens" << 'PY'
import csv, statistics, sys
out, seeds, pop, gens = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
budget = pop * (gens + 1)
points = list(range(pop, budget + 1, pop))
rows = {}
for method, name in (("ga", "ga.csv"), ("cmaes", "cmaes.csv")):
    curves = []
    for seed in range(1, seeds + 1):
        hist = [(int(r["evaluations"]), float(r["best_f"])) for r in csv.DictReader(open(f"{out}/{method}-{seed}/{name}"))]
        # best so far at each evaluation count (the GA evaluates only changed individuals: fewer per generation)
        curves.append([max([f for e, f in hist if e <= p], default=float("nan")) for p in points])
    rows[method] = curves
with open(f"{out}/compare.csv", "w") as f:
    w = csv.writer(f)
    w.writerow(["evaluations"] + [f"{m}_{s}" for m in ("ga", "cmaes") for s in ("q25", "median", "q75", "runs")])
    for i, p in enumerate(points):
        cells = [p]
        for m in ("ga", "cmaes"):
            v = sorted(c[i] for c in rows[m] if c[i] == c[i])
            if len(v) >= 2:
                q = statistics.quantiles(v, n=4)
                cells += [q[0], statistics.median(v), q[2], len(v)]
            else:
                cells += ["", v[0] if v else "", "", len(v)]
        w.writerow(cells)
print(open(f"{out}/compare.csv").read())
PY
"$bin" plot "$out/compare.csv" --x evaluations --y ga_median,ga_q25,ga_q75,cmaes_median,cmaes_q25,cmaes_q75 \
  --title "Best fitness so far: GA against CMA-ES ($seeds seeds, population $pop)" --xlabel "evaluations" \
  --ylabel "best fitness" --out "$out/compare.png" > /dev/null
echo "compare_optimizers: $out/compare.csv, $out/compare.png"
