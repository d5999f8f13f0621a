#!/usr/bin/env python3
"""One episode's row for the full-chain scripts (full_chain.sh, gpu_episode.sh): from a run's
metrics.json, its real-time factor and the stage means it reports (sense, perceive and volumes
in ms per frame set, act in ms per step), NaN for a stage the run did not time."""
import json
import sys

m = json.load(open(sys.argv[1]))["metrics"]


def stage(name):
    return m.get(name, [float("nan")])[0]


print("%.2f %.3f %.3f %.3f %.4f" % (m["real_time_factor"], stage("stage_sense_ms"), stage("stage_perceive_ms"),
                                     stage("stage_volumes_ms"), stage("stage_act_ms")))
