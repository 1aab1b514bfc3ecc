"""A knee device's internal states (the pneumatic chamber pressures) along a prescribed knee
motion: the one integration that inverse dynamics, the induced-acceleration analysis and the
OpenSim stand-in of the cylinder share."""

from __future__ import annotations

import numpy as np


def knee_splines(time_s, knee_rad, knee_velocity_rad_s=None):
    """(θk(t), θ̇k(t)) as cubic splines through the samples [rad, rad/s]; with
    ``knee_velocity_rad_s`` None the rate is the angle spline's derivative (so the two stay
    consistent)."""
    from scipy.interpolate import CubicSpline

    time_s = np.asarray(time_s, float)
    angle = CubicSpline(time_s, np.asarray(knee_rad, float))
    if knee_velocity_rad_s is None:
        return angle, angle.derivative()
    return angle, CubicSpline(time_s, np.asarray(knee_velocity_rad_s, float))


def device_states_along(
    device,
    time_s,
    knee_rad,
    knee_velocity_rad_s,
    friction_Nm: float,
    *,
    method: str,
    rtol: float,
    atol,
) -> tuple[list[np.ndarray] | None, str]:
    """ṡ = f_device(θk(t), θ̇k(t), s) from the device's rest state at the first knee angle,
    with θk, θ̇k the splines of ``knee_splines``, output at ``time_s`` (scipy ``solve_ivp``
    with ``method``, ``rtol``, ``atol``). Returns (one array per state, "") or (None, the
    integrator's message)."""
    from scipy.integrate import solve_ivp

    time_s = np.asarray(time_s, float)
    angle, rate = knee_splines(time_s, knee_rad, knee_velocity_rad_s)

    def rates(t, state):
        derivative = device.state_derivative(
            float(angle(t)), float(rate(t)), list(state), friction_Nm
        )
        return np.asarray(derivative, dtype=float)

    start = [float(v) for v in device.initial_state(float(angle(time_s[0])))]
    solution = solve_ivp(
        rates,
        (float(time_s[0]), float(time_s[-1])),
        start,
        method=method,
        t_eval=time_s,
        rtol=rtol,
        atol=atol,
    )
    if not solution.success or solution.y.shape[1] != len(time_s):
        return None, str(solution.message)
    return [solution.y[i] for i in range(solution.y.shape[0])], ""
