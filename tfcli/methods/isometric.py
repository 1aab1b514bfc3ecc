"""Maximal isometric hip moments of a muscle set: the dynamometer model (seed 000, "Models").

At every hip angle of the dynamometer, the muscles of one group are fully activated and
the others are passive (a = 0: their passive fibre force still acts, as on the
dynamometer); each muscle–tendon unit is in static equilibrium (elastic tendon: the
tendon force balances the fibre force, ``muscle.equilibrium_normalized_tendon_force``).
The hip moment is Σ F_T,i · r_hip,i with r = −∂L/∂q (flexion positive).

    M_flexion(θ)   =  Σ_i F_T,i(a_i = [i is a flexor],  l_MT,i(θ)) · r_i(θ)
    M_extension(θ) = −Σ_i F_T,i(a_i = [i is an extensor], l_MT,i(θ)) · r_i(θ)

Both are returned as magnitudes in the dynamometer's sense (positive numbers when the
muscles can push in the tested direction), the clinical sign of the input curves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tfcli.core import muscle as hill
from tfcli.core.paths import MusclePath, moment_arms, path_length


@dataclass(frozen=True)
class IsometricMoments:
    """Model isometric hip moments over the tested angles, with per-muscle contributions."""

    hip_angle_rad: np.ndarray
    flexion_moment_Nm: np.ndarray  # magnitude, flexors active
    extension_moment_Nm: np.ndarray  # magnitude, extensors active
    flexion_contributions_Nm: dict[str, np.ndarray]  # signed hip moment of each muscle, flexion test
    extension_contributions_Nm: dict[str, np.ndarray]  # signed hip moment of each muscle, extension test
    normalized_fiber_length_flexion: dict[str, np.ndarray]
    normalized_fiber_length_extension: dict[str, np.ndarray]
    musculotendon_length_m: dict[str, np.ndarray]


def musculotendon_geometry(paths: dict[str, MusclePath], hip_angle_rad: np.ndarray, knee_angle_rad: float, coordinates: int):
    """Length [m] and hip moment arm [m] of every path over the hip angles (knee fixed)."""
    hip = np.asarray(hip_angle_rad, dtype=float)
    q = [hip, np.full_like(hip, knee_angle_rad)] + [np.zeros_like(hip)] * (coordinates - 2)
    lengths = {name: np.asarray(path_length(path, q), dtype=float) * np.ones_like(hip) for name, path in paths.items()}
    arms = {name: np.asarray(moment_arms(path, q)[0], dtype=float) * np.ones_like(hip) for name, path in paths.items()}
    return lengths, arms


def isometric_hip_moments(
    muscles: list[hill.MuscleParameters],
    paths: dict[str, MusclePath],
    hip_action: dict[str, str],
    hip_angle_rad: np.ndarray,
    knee_angle_rad: float = 0.0,
    coordinates: int = 2,
    geometry=None,
) -> IsometricMoments:
    """Maximal isometric flexion and extension hip moments [N·m] at each hip angle.

    ``hip_action[name]`` is "flexor", "extensor" or "none" (always passive).
    ``geometry`` may carry precomputed ``musculotendon_geometry`` output (it does not depend
    on the Hill parameters, so the fit computes it once).
    """
    hip = np.asarray(hip_angle_rad, dtype=float)
    lengths, arms = geometry if geometry is not None else musculotendon_geometry(paths, hip, knee_angle_rad, coordinates)
    results = {}
    for test in ("flexor", "extensor"):
        contributions, fibre = {}, {}
        for parameters in muscles:
            name = parameters.name
            activation = np.full_like(hip, 1.0 if hip_action.get(name) == test else 0.0)
            if parameters.rigid_tendon:
                force = hill.rigid_tendon_force(parameters, activation, lengths[name], 0.0)
                state = None
            else:
                tendon = hill.equilibrium_normalized_tendon_force(parameters, activation, lengths[name], 0.0)
                force = tendon * parameters.max_isometric_force_N
                state = hill.muscle_state(parameters, activation, lengths[name], 0.0, tendon, normalized_tendon_force_rate=0.0)
            contributions[name] = np.asarray(force) * arms[name]
            if state is not None:
                fibre[name] = np.asarray(state.normalized_fiber_length) * np.ones_like(hip)
        results[test] = (contributions, fibre)
    flexion = sum(results["flexor"][0].values())
    extension = -sum(results["extensor"][0].values())
    return IsometricMoments(
        hip_angle_rad=hip,
        flexion_moment_Nm=np.asarray(flexion),
        extension_moment_Nm=np.asarray(extension),
        flexion_contributions_Nm=results["flexor"][0],
        extension_contributions_Nm=results["extensor"][0],
        normalized_fiber_length_flexion=results["flexor"][1],
        normalized_fiber_length_extension=results["extensor"][1],
        musculotendon_length_m=lengths,
    )
