"""OpenSim 4.6 side of the seed-003 muscle-set check (own process: opensim and casadi clash).

Usage: python forward_reference.py MODEL.osim INPUT.json OUTPUT.json

INPUT: {"muscles": [gait2392 muscle names], "poses_deg": [[hip, knee, ankle], ...]} with
knee flexion positive (gait2392's knee_angle_r is negative in flexion). OUTPUT:
{"lengths_m": {muscle: [musculotendon length per pose]}} computed by OpenSim on the full
gait2392 model (wrap surfaces, conditional and moving path points, its knee kinematics).
"""

from __future__ import annotations

import json
import math
import sys

import opensim as osim


def main(model_path: str, input_path: str, output_path: str) -> None:
    with open(input_path, encoding="utf-8") as handle:
        request = json.load(handle)
    model = osim.Model(model_path)
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    muscles = model.getMuscles()
    lengths = {name: [] for name in request["muscles"]}
    for hip, knee, ankle in request["poses_deg"]:
        coordinates.get("hip_flexion_r").setValue(state, math.radians(hip), False)
        coordinates.get("knee_angle_r").setValue(state, -math.radians(knee), False)
        coordinates.get("ankle_angle_r").setValue(state, math.radians(ankle), False)
        model.realizePosition(state)
        for name in request["muscles"]:
            lengths[name].append(muscles.get(name).getLength(state))
    with open(output_path, "w", encoding="utf-8") as handle:
        json.dump({"lengths_m": lengths}, handle)


if __name__ == "__main__":
    main(*sys.argv[1:4])
