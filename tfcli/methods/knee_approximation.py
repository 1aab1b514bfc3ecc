"""A memoryless stand-in for the pneumatic knee's cylinder, for models without device states.

The pneumatic cylinder's moment depends on the two chamber pressures, which are ODE states
(``tfcli.core.devices.PneumaticKnee``). A model format that only offers forces of the knee
angle and velocity (OpenSim's ``ExpressionBasedCoordinateForce``) cannot hold it. The
closest such force in the least-squares sense over a swing is found here:

    M_cyl(t) = −(P1 − P2)·A·∂δ/∂θk            (the device's own cylinder moment, N·m)
    M_cyl(t) ≈ M0 − k·θk(t) − c·θ̇k(t)         (fitted: k ≥ 0 N·m/rad, c ≥ 0 N·m·s/rad)

where P1, P2 follow the device's chamber equations along a prescribed knee motion θk(t)
(from the device's rest state P1 = P2 = P0 at t = 0), integrated with scipy's Radau
(rtol 1e-9). Bounded linear least squares (``scipy.optimize.lsq_linear``) on the unknowns
(M0, k, c); k, c ≥ 0 keep the stand-in passive (a spring and a damper, rest angle
M0/k). The residual (RMS and largest difference) says how good the stand-in is; whoever
writes it out must report it.

The knee motion is the subject's measured mean swing when there is one, otherwise the
reference cycle θk = ½θp(1 − cos 2πt/T) with T = 0.45 s, θp = 1.15 rad (66°), the cycle
docs/devices.md characterises the pneumatic template with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REFERENCE_CYCLE_PERIOD_S = 0.45
REFERENCE_CYCLE_PEAK_RAD = 1.15


@dataclass(frozen=True)
class KneeMotion:
    """A prescribed knee motion: time [s], knee flexion [rad] and its rate [rad/s]."""

    time_s: np.ndarray
    knee_rad: np.ndarray
    knee_velocity_rad_s: np.ndarray
    source: str

    @classmethod
    def reference_cycle(
        cls,
        period_s: float = REFERENCE_CYCLE_PERIOD_S,
        peak_rad: float = REFERENCE_CYCLE_PEAK_RAD,
        points: int = 181,
    ) -> "KneeMotion":
        """θk = ½θp(1 − cos 2πt/T), θ̇k = ½θp·(2π/T)·sin 2πt/T, from and back to full extension."""
        time = np.linspace(0.0, period_s, points)
        phase = 2.0 * math.pi * time / period_s
        return cls(
            time,
            0.5 * peak_rad * (1.0 - np.cos(phase)),
            0.5 * peak_rad * (2.0 * math.pi / period_s) * np.sin(phase),
            f"reference cycle ½·{math.degrees(peak_rad):.0f}°·(1 − cos 2πt/{period_s:g} s)",
        )


@dataclass(frozen=True)
class LinearKneeFit:
    """M ≈ M0 − k·θ − c·θ̇ [N·m], fitted to a device moment over a knee motion."""

    offset_Nm: float
    stiffness_Nm_per_rad: float
    damping_Nm_s_per_rad: float
    rms_moment_Nm: float  # RMS of the device moment that was fitted
    rms_residual_Nm: float
    max_residual_Nm: float
    motion_source: str

    @property
    def rest_angle_rad(self) -> float:
        """θr = M0/k, where the spring part is relaxed (NaN without a spring part)."""
        return self.offset_Nm / self.stiffness_Nm_per_rad if self.stiffness_Nm_per_rad else math.nan

    def moment(self, knee_rad, knee_velocity_rad_s):
        """The fitted moment M0 − k·θ − c·θ̇ [N·m] (NumPy)."""
        return (
            self.offset_Nm
            - self.stiffness_Nm_per_rad * np.asarray(knee_rad)
            - self.damping_Nm_s_per_rad * np.asarray(knee_velocity_rad_s)
        )


def cylinder_moment_along(device, motion: KneeMotion) -> np.ndarray:
    """The pneumatic cylinder moment [N·m] at ``motion.time_s`` when the knee follows ``motion``.

    The chamber pressures start at the device's rest state and follow its own
    ``state_derivative`` with θk(t), θ̇k(t) interpolated by a cubic spline of the samples
    (the velocity samples are the spline's, so angle and rate stay consistent) — only the
    device is simulated, not the leg.
    """
    from tfcli.methods.device_states import device_states_along, knee_splines

    pressures, failure = device_states_along(
        device,
        motion.time_s,
        motion.knee_rad,
        motion.knee_velocity_rad_s,
        0.0,
        method="Radau",
        rtol=1e-9,
        atol=1e-3,  # Pa
    )
    if pressures is None:
        raise RuntimeError(f"the chamber pressures could not be integrated: {failure}")
    angle, rate = knee_splines(motion.time_s, motion.knee_rad, motion.knee_velocity_rad_s)
    moments = [
        device.moment_components(
            float(angle(time)), float(rate(time)), [p[i] for p in pressures], 0.0
        )["cylinder"]
        for i, time in enumerate(motion.time_s)
    ]
    return np.asarray(moments, dtype=float)


def fit_linear_knee(moment_Nm, motion: KneeMotion) -> LinearKneeFit:
    """Bounded least squares of M ≈ M0 − k·θ − c·θ̇ with k, c ≥ 0 (see the module docstring)."""
    from scipy.optimize import lsq_linear

    moment = np.asarray(moment_Nm, dtype=float)
    angle = np.asarray(motion.knee_rad, dtype=float)
    rate = np.asarray(motion.knee_velocity_rad_s, dtype=float)
    design = np.column_stack([np.ones_like(angle), -angle, -rate])  # unknowns (M0, k, c)
    result = lsq_linear(design, moment, bounds=([-np.inf, 0.0, 0.0], [np.inf, np.inf, np.inf]))
    offset, stiffness, damping = (float(v) for v in result.x)
    residual = design @ result.x - moment
    return LinearKneeFit(
        offset_Nm=offset,
        stiffness_Nm_per_rad=stiffness,
        damping_Nm_s_per_rad=damping,
        rms_moment_Nm=float(np.sqrt(np.mean(moment**2))),
        rms_residual_Nm=float(np.sqrt(np.mean(residual**2))),
        max_residual_Nm=float(np.max(np.abs(residual))),
        motion_source=motion.source,
    )


def pneumatic_cylinder_fit(device, motion: KneeMotion | None = None) -> LinearKneeFit:
    """The linear spring–damper closest to the pneumatic cylinder over ``motion`` (default: the
    reference cycle)."""
    motion = motion or KneeMotion.reference_cycle()
    return fit_linear_knee(cylinder_moment_along(device, motion), motion)
