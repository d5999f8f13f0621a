"""Debian's python3-cmaes on the problems of tests/bench/cmaes_functions.lua: the same box
[-5, 5]^9 (the optimum at x = 1), start at its centre with sigma 3, population 10, 10 seeds;
prints the evaluations each seed needs to reach the target (-1: not within the budget)."""
import math
import sys

import numpy as np
from cmaes import CMA

FUNCTIONS = {
    "sphere": lambda x: float(np.sum(x ** 2)),
    "rosenbrock": lambda x: float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)),
    "rastrigin": lambda x: float(10 * len(x) + np.sum(x ** 2 - 10 * np.cos(2 * math.pi * x))),
}


def run(name, seeds=10, population=10, budget=100000):
    target = 10.0 if name == "rastrigin" else 1e-8
    counts = []
    for seed in range(1, seeds + 1):
        opt = CMA(mean=np.zeros(9), sigma=3.0, bounds=np.array([[-5.0, 5.0]] * 9), population_size=population, seed=seed)
        evals, reached = 0, -1
        while evals < budget and reached < 0:
            batch = []
            for _ in range(opt.population_size):
                x = opt.ask()
                v = FUNCTIONS[name](x - 1.0)
                evals += 1
                if v < target and reached < 0:
                    reached = evals
                batch.append((x, v))
            opt.tell(batch)
            if opt.should_stop():
                break
        counts.append(reached)
    return counts


if __name__ == "__main__":
    fn = sys.argv[1] if len(sys.argv) > 1 else "sphere"
    print("reference " + fn + " " + " ".join(str(c) for c in run(fn)))
