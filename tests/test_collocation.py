"""Direct collocation layer (tfcli.ocp.collocation) against problems with known answers.

Every reference value is derived in the test's docstring (Kirk 1970 / Bryson & Ho 1975
style problems) or computed independently (scipy solve_ivp, scipy brentq on a
closed-form objective).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tfcli.core import backend as B
from tfcli.errors import ComputationError, InputError
from tfcli.ocp.collocation import (
    SUCCESS_STATUSES,
    Collocation,
    CollocationOptions,
    Control,
    ControlRateTerm,
    EndpointConstraint,
    EndpointTerm,
    FinalTime,
    IntegralTerm,
    OptimalControlProblem,
    Parameter,
    PathConstraint,
    State,
    TrajectoryGuess,
    random_guesses,
    solve,
    solve_multistart,
)


def double_integrator(
    final_x=1.0, final_tolerance=0.0, control_bounds=(-math.inf, math.inf), **overrides
):
    """x'' = u, x(0) = v(0) = 0, x(1) = final_x (± tolerance), v(1) = 0, min ∫u² dt."""
    settings = dict(
        states=(
            State("x", initial=0.0, final=final_x, final_tolerance=final_tolerance),
            State("v", initial=0.0, final=0.0),
        ),
        controls=(Control("u", *control_bounds),),
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        final_time=1.0,
        name="double_integrator",
    )
    settings.update(overrides)
    return OptimalControlProblem(**settings)


def pendulum(gravity_over_length=1.0):
    """θ'' = u − (g/l) sin θ − 0.1 θ', |u| ≤ 0.6, from hanging at rest to upright at rest in 8 s,
    min ∫u²."""
    return OptimalControlProblem(
        states=(
            State("theta", -10, 10, initial=0.0, final=math.pi),
            State("omega", -10, 10, initial=0.0, final=0.0),
        ),
        controls=(Control("torque", -0.6, 0.6),),
        parameters=(Parameter("gravity_over_length", value=gravity_over_length),),
        dynamics=lambda t, x, u, p: [x[1], u[0] - p[0] * B.sin(x[0]) - 0.1 * x[1]],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        final_time=8.0,
        name="pendulum_swing_up",
    )


# --------------------------------------------------------------------------- (1)
@pytest.mark.parametrize("symbol", ["SX", "MX"])
def test_minimum_effort_double_integrator_matches_analytic_optimum(symbol):
    """Euler–Lagrange: u = a + b t with x(1) = 1, v(1) = 0 → u = 6 − 12 t, J* = ∫(6 − 12t)² dt =
    12."""
    solution = solve(double_integrator(), CollocationOptions(mesh_intervals=20, symbol=symbol))
    assert solution.success, solution.return_status
    assert solution.return_status in SUCCESS_STATUSES
    assert abs(solution.objective - 12.0) / 12.0 < 1e-5
    np.testing.assert_allclose(solution.control("u"), 6 - 12 * solution.time, atol=1e-4)
    np.testing.assert_allclose(
        solution.control_midpoints[:, 0], 6 - 12 * solution.time_midpoints, atol=1e-4
    )
    # x = 3t² − 2t³ (integral of the optimal control)
    np.testing.assert_allclose(
        solution.state("x"), 3 * solution.time**2 - 2 * solution.time**3, atol=1e-6
    )
    assert solution.constraint_violation < 1e-8


def test_casadi_function_dynamics_and_endpoint_constraint_give_the_same_optimum():
    """The terminal position as an endpoint constraint x(tf) − 1 = 0 and the dynamics as a
    casadi.Function reproduce J* = 12."""
    import casadi as ca

    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    dynamics = ca.Function("dynamics", [t, x, u, p], [ca.vertcat(x[1], u[0])])
    problem = double_integrator(
        states=(State("x", initial=0.0), State("v", initial=0.0, final=0.0)),
        dynamics=dynamics,
        endpoint_constraints=(EndpointConstraint("reach", lambda tf, x0, xf, p: [xf[0] - 1.0]),),
    )
    solution = solve(problem, CollocationOptions(mesh_intervals=10))
    assert solution.success
    assert abs(solution.objective - 12.0) / 12.0 < 1e-5
    assert abs(solution.state("x")[-1] - 1.0) < 1e-8


def test_terminal_tolerance_becomes_a_box_constraint():
    """|x(1) − 1| ≤ 0.1: for a reach d the optimum costs 12 d², so the solver stops at d = 0.9, J =
    9.72."""
    solution = solve(double_integrator(final_tolerance=0.1), CollocationOptions(mesh_intervals=10))
    assert solution.success
    assert abs(solution.state("x")[-1] - 0.9) < 1e-6
    assert abs(solution.objective - 12 * 0.81) / 9.72 < 1e-5


def test_regularization_term_is_reported_separately():
    """w ∫(u/s)² with s = 2 multiplies the cost by (1 + w/4): same u, Lagrange 12, regulariser 3
    w."""
    weight = 0.01
    problem = double_integrator(controls=(Control("u", scale=2.0),), regularization_weight=weight)
    solution = solve(problem, CollocationOptions(mesh_intervals=10))
    assert solution.success
    assert solution.regularization_weight == weight
    assert abs(solution.objective_terms["lagrange"] - 12.0) < 1e-6
    assert abs(solution.objective_terms["regularization"] - 3 * weight) < 1e-8
    assert abs(solution.objective - (12.0 + 3 * weight)) < 1e-6


def test_named_terms_equal_their_parts_and_report_only_terms_do_not_act():
    """Double integrator with the goal 'effort' ∫u² (weight 2), a report-only term ∫x² (weight
    0), an endpoint term v(1)+x(1) (weight 0.5) and a control-rate term (weight 0, report only).

    u = 6 − 12t is still optimal (the weight-0 terms are not in the NLP, the endpoint term is
    constant under the terminal constraints), so effort = 12 and, with x = 3t² − 2t³,
    ∫x² dt = ∫(3t² − 2t³)² dt = 9/5 − 2 + 4/7 = 13/35 (Simpson with midpoints integrates a
    degree-6 polynomial to O(h⁴): 1e-5 at N = 40); rate: ∫(du/dt)² = 144 for the linear u."""
    problem = double_integrator(
        lagrange=None,
        objective_terms=(
            IntegralTerm("effort", lambda t, x, u, p: u["u"] ** 2, 2.0),
            IntegralTerm("position_squared", lambda t, x, u, p: x["x"] ** 2, 0.0),
            EndpointTerm("terminal_sum", lambda tf, x, p: x["v"] + x["x"], 0.5),
            ControlRateTerm("control_rate", 0.0),
        ),
    )
    solution = solve(problem, CollocationOptions(mesh_intervals=40))
    assert solution.success, solution.return_status
    values, weights, terms = solution.term_values, solution.term_weights, solution.objective_terms
    assert list(terms) == [
        "effort",
        "position_squared",
        "terminal_sum",
        "regularization",
        "control_rate",
    ]
    assert values["effort"] == pytest.approx(12.0, rel=1e-6)
    assert values["position_squared"] == pytest.approx(13 / 35, rel=1e-5)
    assert values["terminal_sum"] == pytest.approx(1.0, abs=1e-9)
    assert values["control_rate"] == pytest.approx(144.0, rel=1e-6)
    for name in values:
        assert terms[name] == pytest.approx(weights[name] * values[name], rel=1e-12, abs=1e-15)
    assert solution.objective == pytest.approx(sum(terms.values()), rel=1e-12)
    assert solution.objective == pytest.approx(2 * 12.0 + 0.5, rel=1e-6)
    # the quadrature is the objective's: Simpson over nodes and interval midpoints
    u, um, h = solution.control("u"), solution.control_midpoints[:, 0], 1.0 / 40
    simpson = float(np.sum(h / 6 * (u[:-1] ** 2 + 4 * um**2 + u[1:] ** 2)))
    assert values["effort"] == pytest.approx(simpson, rel=1e-12)


def test_control_rate_term_smooths_a_chattering_control():
    """Min ∫(u − square wave)² dt tracks a ±1 square wave switching every interval (total
    variation ≈ 2 per interval); a control-rate term of weight 1e-2 halves the variation, and
    its reported value is Σ Δu²/h of the solution."""

    def problem(rate_weight):
        wave = lambda t: B.tanh(50 * B.sin(20 * math.pi * t))  # noqa: E731
        return OptimalControlProblem(
            states=(State("x", initial=0.0),),
            controls=(Control("u", -2, 2),),
            dynamics=lambda t, x, u, p: [u[0]],
            objective_terms=(
                IntegralTerm("tracking", lambda t, x, u, p: (u[0] - wave(t)) ** 2),
                ControlRateTerm("control_rate", rate_weight, ("u",)),
            ),
            final_time=1.0,
        )

    options = CollocationOptions(mesh_intervals=20, control_midpoints="interpolated")
    free = solve(problem(0.0), options)
    smooth = solve(problem(1e-2), options)
    assert free.success and smooth.success
    variation = lambda s: float(np.sum(np.abs(np.diff(s.control("u")))))  # noqa: E731
    assert variation(smooth) < 0.5 * variation(free)
    u = smooth.control("u")
    assert smooth.term_values["control_rate"] == pytest.approx(
        float(np.sum(np.diff(u) ** 2) / (1.0 / 20)), rel=1e-9
    )


def test_parameters_are_passed_by_name_and_an_unknown_name_says_which_exist():
    problem = pendulum()
    named = OptimalControlProblem(
        **{
            **problem.__dict__,
            "dynamics": lambda t, x, u, p: [
                x["omega"],
                u["torque"] - p["gravity_over_length"] * B.sin(x["theta"]) - 0.1 * x["omega"],
            ],
        }
    )
    options = CollocationOptions(mesh_intervals=30)
    by_position, by_name = solve(problem, options), solve(named, options)
    assert by_name.success
    assert by_name.objective == pytest.approx(by_position.objective, rel=1e-12)
    wrong = OptimalControlProblem(
        **{**problem.__dict__, "dynamics": lambda t, x, u, p: [x[1], p["gravity"]]}
    )
    with pytest.raises(KeyError, match="gravity_over_length"):
        solve(wrong, options)


def test_duplicate_or_negative_objective_terms_are_refused():
    term = IntegralTerm("effort", lambda t, x, u, p: u[0] ** 2)
    with pytest.raises(InputError, match="duplicate"):
        solve(double_integrator(lagrange=None, objective_terms=(term, term)))
    with pytest.raises(InputError, match="weight"):
        solve(double_integrator(objective_terms=(IntegralTerm("e", term.integrand, -1.0),)))
    with pytest.raises(InputError, match="declared control"):
        solve(double_integrator(objective_terms=(ControlRateTerm("rate", 1.0, ("w",)),)))


# --------------------------------------------------------------------------- (2)
def test_minimum_time_double_integrator_with_free_final_time():
    """Bang-bang |u| ≤ 1 rest to rest over distance 1: u = +1 then −1, switch at tf/2, tf* = 2 √1 =
    2."""
    problem = double_integrator(
        control_bounds=(-1.0, 1.0),
        lagrange=None,
        mayer=lambda tf, x, p: tf,
        final_time=FinalTime(0.5, 5.0),
    )
    solution = solve(problem, CollocationOptions(mesh_intervals=40))
    assert solution.success, solution.return_status
    assert abs(solution.final_time - 2.0) < 1e-3
    assert abs(solution.time[-1] - solution.final_time) < 1e-12
    assert abs(solution.objective_terms["mayer"] - solution.final_time) < 1e-12
    early = solution.time < 0.9
    late = solution.time > 1.1
    np.testing.assert_allclose(solution.control("u")[early], 1.0, atol=1e-3)
    np.testing.assert_allclose(solution.control("u")[late], -1.0, atol=1e-3)


def test_state_path_constraint_bryson_ho():
    """Bryson & Ho 1975 ch. 3 state-inequality example: x'' = u, x(0)=0, v(0)=1, x(1)=0, v(1)=−1, x
    ≤ l, min ½∫u².
    For l ≤ 1/6 the optimum is J* = 4/(9 l); l = 1/9 → J* = 4 (constraint active on [3l, 1−3l])."""
    limit = 1.0 / 9.0
    problem = OptimalControlProblem(
        states=(State("x", initial=0.0, final=0.0), State("v", initial=1.0, final=-1.0)),
        controls=(Control("u"),),
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        lagrange=lambda t, x, u, p: 0.5 * u[0] ** 2,
        path_constraints=(PathConstraint("x_max", lambda t, x, u, p: [x[0]], upper=limit),),
        final_time=1.0,
    )
    solution = solve(problem, CollocationOptions(mesh_intervals=30))
    assert solution.success
    assert abs(solution.objective - 4.0) / 4.0 < 1e-5
    # enforced at nodes and Hermite–Simpson midpoints (within the IPOPT tolerance)
    assert solution.states[:, 0].max() <= limit + 1e-6
    assert solution.state_midpoints[:, 0].max() <= limit + 1e-6
    # active on the middle third
    middle = (solution.time > 0.4) & (solution.time < 0.6)
    np.testing.assert_allclose(solution.states[middle, 0], limit, atol=1e-5)


# --------------------------------------------------------------------------- (3)
def test_pendulum_swing_up_resimulates_to_the_terminal_state():
    """The optimal torques, interpolated as the transcription represents them, integrated by
    solve_ivp (rtol 1e-10) end within 1e-4 rad and 1e-4 rad/s of the upright rest target."""
    solution = solve(pendulum(), CollocationOptions(mesh_intervals=50))
    assert solution.success, solution.return_status

    def right_hand_side(t, y):
        torque = float(solution.interpolate(t)["controls"][0])
        return [y[1], torque - math.sin(y[0]) - 0.1 * y[1]]

    result = solve_ivp(
        right_hand_side, (0.0, 8.0), [0.0, 0.0], rtol=1e-10, atol=1e-12, max_step=0.04
    )
    assert result.success
    assert abs(result.y[0, -1] - math.pi) < 1e-4
    assert abs(result.y[1, -1]) < 1e-4
    # the collocated trajectory itself matches the re-simulation along the way
    resimulated = np.array([np.interp(solution.time, result.t, result.y[i]) for i in range(2)]).T
    np.testing.assert_allclose(solution.states, resimulated, atol=1e-3)


def test_hermite_interpolant_passes_through_nodes_and_midpoints():
    """The Hermite defect makes the cubic through (x_k, f_k, x_{k+1}, f_{k+1}) hit x_{k+½}."""
    solution = solve(pendulum(), CollocationOptions(mesh_intervals=20))
    at_nodes = solution.interpolate(solution.time)
    at_midpoints = solution.interpolate(solution.time_midpoints)
    np.testing.assert_allclose(at_nodes["states"], solution.states, atol=1e-12)
    np.testing.assert_allclose(at_nodes["controls"], solution.controls, atol=1e-12)
    np.testing.assert_allclose(at_midpoints["states"], solution.state_midpoints, atol=1e-7)
    np.testing.assert_allclose(at_midpoints["controls"], solution.control_midpoints, atol=1e-12)


# --------------------------------------------------------------------------- (4)
def test_free_damper_coefficient_reaches_analytic_optimum():
    """ẋ = −c x + u, x(0) = 1, x(1) = 0, min ∫u² dt + β c².
    For fixed c, x(1) = e^{−c} x0 + ∫₀¹ e^{−c(1−s)} u ds = 0; the minimum-energy control costs
    ∫u² = (e^{−c} x0)² / W with the Gramian W = ∫₀¹ e^{−2c(1−s)} ds = (1 − e^{−2c})/(2c),
    i.e. J(c) = 2c / (e^{2c} − 1) for x0 = 1; c* solves d/dc [J(c) + β c²] = 0 (brentq, 1e-14)."""
    beta = 0.2

    def total(c):
        return 2 * c / math.expm1(2 * c) + beta * c * c

    def slope(c):
        return (2 * math.expm1(2 * c) - 4 * c * math.exp(2 * c)) / math.expm1(
            2 * c
        ) ** 2 + 2 * beta * c

    optimum = brentq(slope, 1e-6, 10.0, xtol=1e-14)
    problem = OptimalControlProblem(
        states=(State("x", initial=1.0, final=0.0),),
        controls=(Control("u"),),
        parameters=(Parameter("damping_per_s", 0.0, 10.0, scale=1.0, guess=0.5),),
        dynamics=lambda t, x, u, p: [-p[0] * x[0] + u[0]],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        mayer=lambda tf, x, p: beta * p[0] ** 2,
        final_time=1.0,
    )
    solution = solve(problem, CollocationOptions(mesh_intervals=20))
    assert solution.success
    assert abs(solution.parameters["damping_per_s"] - optimum) / optimum < 1e-5
    assert abs(solution.objective - total(optimum)) / total(optimum) < 1e-5
    # fixing it at the optimum through parameter_values gives the same objective
    fixed = Collocation(problem, CollocationOptions(mesh_intervals=20)).solve(
        parameter_values={"damping_per_s": optimum}
    )
    assert fixed.success
    assert abs(fixed.parameters["damping_per_s"] - optimum) < 1e-12
    assert abs(fixed.objective - solution.objective) / solution.objective < 1e-6


# --------------------------------------------------------------------------- (5)
def implicit_rate_problems():
    """A force F driving a unit mass with a rate law that is implicit in dF/dt = z:
    z + z³/3 = u − F. Explicitly z = 2 sinh(asinh(1.5 (u − F))/3) (Cardano, one real root)."""
    states = (
        State("x", initial=0.0, final=0.02),
        State("v", initial=0.0, final=0.0),
        State("F", -5, 5, initial=0.0),
    )

    def rate(c):
        return 2 * B.sinh(B.arcsinh(1.5 * c) / 3)

    explicit = OptimalControlProblem(
        states=states,
        controls=(Control("u", -10, 10),),
        dynamics=lambda t, x, u, p: [x[1], x[2], rate(u[0] - x[2])],
        lagrange=lambda t, x, u, p: u[0] ** 2 + 0.1 * rate(u[0] - x[2]) ** 2,
        final_time=1.0,
    )
    implicit = OptimalControlProblem(
        states=states,
        controls=(Control("u", -10, 10),),
        algebraics=(Control("force_rate", -20, 20, scale=2.0),),
        dynamics=lambda t, x, u, z, p: [x[1], x[2], z[0]],
        residual=lambda t, x, u, z, p: [z[0] + z[0] ** 3 / 3 - (u[0] - x[2])],
        lagrange=lambda t, x, u, z, p: u[0] ** 2 + 0.1 * z[0] ** 2,
        final_time=1.0,
    )
    return explicit, implicit, rate


@pytest.mark.parametrize("method", ["hermite-simpson", "trapezoidal"])
def test_implicit_form_matches_explicit_form(method):
    """The residual holds at every collocation point, so both forms are the same discrete
    problem."""
    explicit, implicit, rate = implicit_rate_problems()
    options = CollocationOptions(mesh_intervals=30, method=method)
    a, b = solve(explicit, options), solve(implicit, options)
    assert a.success and b.success
    assert abs(a.objective - b.objective) / a.objective < 1e-7
    np.testing.assert_allclose(b.states, a.states, atol=1e-7)
    np.testing.assert_allclose(b.controls, a.controls, atol=1e-6)
    np.testing.assert_allclose(
        b.algebraics[:, 0], rate(b.controls[:, 0] - b.states[:, 2]), atol=1e-8
    )
    if method == "hermite-simpson":
        np.testing.assert_allclose(
            b.algebraic_midpoints[:, 0],
            rate(b.control_midpoints[:, 0] - b.state_midpoints[:, 2]),
            atol=1e-8,
        )


# --------------------------------------------------------------------------- (6)
def test_convergence_orders_trapezoidal_2_hermite_simpson_4():
    """ẋ = u, x(0) = 1, x(1) = 0, min ∫(x² + u²): x = sinh(1 − t)/sinh 1, J* = coth 1.
    Halving h divides the objective error by ≈ 2² (trapezoidal) and ≈ 2⁴ (Hermite–Simpson)."""
    problem = OptimalControlProblem(
        states=(State("x", initial=1.0, final=0.0),),
        controls=(Control("u"),),
        dynamics=lambda t, x, u, p: [u[0]],
        lagrange=lambda t, x, u, p: x[0] ** 2 + u[0] ** 2,
        final_time=1.0,
    )
    exact = 1 / math.tanh(1.0)
    orders = {}
    for method in ("trapezoidal", "hermite-simpson"):
        errors = []
        for intervals in (4, 8, 16):
            solution = solve(
                problem,
                CollocationOptions(method=method, mesh_intervals=intervals, tolerance=1e-13),
            )
            assert solution.success
            errors.append(abs(solution.objective - exact))
        orders[method] = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders["trapezoidal"] - 2.0) < 0.2), orders
    assert np.all(np.abs(orders["hermite-simpson"] - 4.0) < 0.2), orders


# --------------------------------------------------------------------------- (7)
def test_warm_start_reduces_iterations():
    """Re-solving at g/l = 1.05 from the g/l = 1 solution (primal + multipliers) takes fewer
    IPOPT iterations than a cold start and lands on the same optimum."""
    collocation = Collocation(pendulum(), CollocationOptions(mesh_intervals=40))
    first = collocation.solve()
    cold = collocation.solve(parameter_values={"gravity_over_length": 1.05})
    warm = collocation.solve(first, parameter_values={"gravity_over_length": 1.05})
    assert first.success and cold.success and warm.success
    assert warm.warm_started and not cold.warm_started
    assert warm.iterations < 0.7 * cold.iterations, (warm.iterations, cold.iterations)
    assert abs(warm.objective - cold.objective) / cold.objective < 1e-6
    # a solution on another mesh is used as a primal (interpolated) guess instead
    other_mesh = Collocation(pendulum(1.05), CollocationOptions(mesh_intervals=25)).solve(first)
    assert other_mesh.success and not other_mesh.warm_started


# --------------------------------------------------------------------------- (8)
def test_infeasible_problem_is_reported_as_failure():
    """|u| ≤ 1 cannot move distance 1 rest to rest in 1 s (that needs 2 s)."""
    solution = solve(
        double_integrator(control_bounds=(-1.0, 1.0)), CollocationOptions(mesh_intervals=20)
    )
    assert not solution.success
    assert solution.return_status not in SUCCESS_STATUSES
    assert solution.return_status  # IPOPT's own words, e.g. Infeasible_Problem_Detected
    assert solution.constraint_violation > 1e-3
    with pytest.raises(ComputationError, match=solution.return_status):
        solution.raise_if_failed()


def test_iteration_limit_is_not_a_success():
    solution = solve(pendulum(), CollocationOptions(mesh_intervals=20, max_iterations=2))
    assert solution.return_status == "Maximum_Iterations_Exceeded"
    assert not solution.success


# --------------------------------------------------------------------------- guesses, multi-start,
# reports
def test_multistart_is_seeded_and_reports_the_spread():
    """A convex problem: every start reaches the same optimum (relative spread < 1e-8)."""
    problem = double_integrator(control_bounds=(-10.0, 10.0))
    options = CollocationOptions(mesh_intervals=10)
    first = solve_multistart(problem, 3, options, seed=7)
    again = solve_multistart(problem, 3, options, seed=7)
    assert first.objectives == again.objectives
    assert all(first.successes)
    assert first.best is first.solutions[first.best_index]
    assert first.best.objective == min(first.objectives)
    assert first.relative_spread < 1e-8
    summary = first.to_dict()
    assert summary["starts"] == 3 and summary["successful_starts"] == 3
    # the seeded guesses really differ
    guesses = random_guesses(problem, 3, seed=7)
    assert len({float(g.controls["u"][0]) for g in guesses}) == 3


def test_guess_kinds_and_trajectory_guess():
    problem = double_integrator()
    collocation = Collocation(problem, CollocationOptions(mesh_intervals=8))
    linear, _, _ = collocation.initial_guess("linear")
    constant, _, _ = collocation.initial_guess("constant")
    # X block first, column-major: x at node k is entry 2k
    np.testing.assert_allclose(linear[0:18:2], np.linspace(0, 1, 9))
    np.testing.assert_allclose(constant[0:18:2], 0.0)
    time = np.linspace(0, 1, 5)
    trajectory = TrajectoryGuess(
        time=time, states={"x": 3 * time**2 - 2 * time**3}, controls={"u": 6 - 12 * time}
    )
    solution = collocation.solve(trajectory)
    assert solution.success
    assert abs(solution.objective - 12.0) < 1e-6
    with pytest.raises(InputError):
        collocation.solve("sideways")


def test_solution_to_dict_is_json_serialisable():
    solution = solve(pendulum(), CollocationOptions(mesh_intervals=10))
    data = json.loads(json.dumps(solution.to_dict()))
    assert data["success"] is True
    assert len(data["states"]["theta"]) == 11
    assert len(data["state_midpoints"]["theta"]) == 10
    assert data["parameters"] == {"gravity_over_length": 1.0}
    assert set(data["objective_terms"]) == {"lagrange", "regularization"}  # no mayer term
    assert set(data["term_values"]) == set(data["objective_terms"])


def test_bad_problem_lists_every_problem():
    problem = OptimalControlProblem(
        states=(
            State("x", lower=1.0, upper=0.0),
            State("x", scale=0.0),
            State("y", 0, 1, initial=2.0),
        ),
        controls=(Control("u"),),
        dynamics=lambda t, x, u, p: [u[0], u[0], u[0]],
        final_time=-1.0,
    )
    with pytest.raises(InputError) as error:
        Collocation(problem)
    assert len(error.value.problems) == 5
    with pytest.raises(InputError, match="dynamics"):
        Collocation(double_integrator(dynamics=lambda t, x, u, p: [x[1]]))
    with pytest.raises(InputError, match="method"):
        Collocation(double_integrator(), CollocationOptions(method="euler"))


def test_twenty_states_hundred_intervals_build_and_solve_fast():
    """Ten coupled masses (20 states, 10 controls), 100 intervals: the mapped point function
    keeps the build well under a second on this machine (bar here: 5 s)."""
    count = 10

    def dynamics(t, x, u, p):
        q, v = x[:count], x[count:]
        springs = [
            (q[k - 1] if k else 0.0) - 2 * q[k] + (q[k + 1] if k < count - 1 else q[k])
            for k in range(count)
        ]
        return list(v) + [u[k] + springs[k] for k in range(count)]

    problem = OptimalControlProblem(
        states=tuple(State(f"q{k}", initial=0.0, final=1.0) for k in range(count))
        + tuple(State(f"v{k}", initial=0.0, final=0.0) for k in range(count)),
        controls=tuple(Control(f"u{k}", -50, 50) for k in range(count)),
        dynamics=dynamics,
        lagrange=lambda t, x, u, p: sum(value**2 for value in u),
        final_time=1.0,
    )
    collocation = Collocation(problem, CollocationOptions(mesh_intervals=100))
    assert collocation.variable_count == 20 * 201 + 10 * 201
    assert collocation.build_time_s < 5.0
    solution = collocation.solve()
    assert solution.success
    assert solution.solve_time_s < 5.0


# --------------------------------------------------------------------------- (7)
def _expanded_derivatives(collocation, w, sigma, lam):
    """Reference: the whole NLP expanded to SX and differentiated by CasADi."""
    import casadi as ca

    x = ca.SX.sym("x", w.size)
    g = ca.Function("g", [collocation._nlp["x"]], [collocation._nlp["g"]]).expand()(x)
    f = ca.Function("f", [collocation._nlp["x"]], [collocation._nlp["f"]]).expand()(x)
    jacobian = ca.Function("J", [x], [ca.jacobian(g, x)])(w)
    hessian = ca.Function("H", [x], [ca.triu(ca.hessian(sigma * f + ca.dot(ca.DM(lam), g), x)[0])])(
        w
    )
    return np.array(jacobian), np.array(hessian)


def _bilinear_free_time_problem():
    """Free final time, a free parameter, a Mayer term, a path constraint, an endpoint
    constraint and an implicit algebraic: every term of the per-point assembly."""
    return OptimalControlProblem(
        states=(
            State("x", -5, 5, initial=0.0),
            State("v", -5, 5, initial=0.0, final=0.0),
            State("F", -5, 5, initial=0.0),
        ),
        controls=(Control("u", -3, 3),),
        algebraics=(Control("force_rate", -20, 20, scale=2.0),),
        parameters=(Parameter("stiffness", 0.1, 4.0, guess=1.0),),
        dynamics=lambda t, x, u, z, p: [x[1], x[2] - p[0] * B.sin(x[0]) * t, z[0]],
        residual=lambda t, x, u, z, p: [z[0] + z[0] ** 3 / 3 - (u[0] - x[2]) * B.cos(t)],
        lagrange=lambda t, x, u, z, p: u[0] ** 2 + 0.1 * z[0] ** 2 * x[1] ** 2 + p[0] * x[0] ** 4,
        mayer=lambda tf, x, p: tf * p[0] + x[0] ** 2 * tf,
        path_constraints=(
            PathConstraint("speed_times_force", lambda t, x, u, z, p: [x[1] * x[2] * t], -1.0, 1.0),
        ),
        endpoint_constraints=(
            EndpointConstraint("reach", lambda tf, x0, xf, p: [xf[0] * p[0] - 1.0 + tf**2 * 0.1]),
        ),
        final_time=FinalTime(0.5, 3.0, guess=1.0),
        regularization_weight=0.01,
    )


@pytest.mark.parametrize("case", ["pendulum", "implicit", "free-time", "trapezoidal"])
def test_per_point_derivatives_equal_the_expanded_ones(case):
    """jac_g and hess_lag assembled from one point's SX derivatives (``derivatives='per-point'``)
    equal CasADi's derivatives of the whole expanded NLP at random points and multipliers
    (to 1e-12 relative): the chain rule of ``Collocation._per_point_derivatives`` is exact."""
    problem = {
        "pendulum": pendulum(),
        "implicit": implicit_rate_problems()[1],
        "free-time": _bilinear_free_time_problem(),
        "trapezoidal": _bilinear_free_time_problem(),
    }[case]
    options = CollocationOptions(
        mesh_intervals=7,
        method="trapezoidal" if case == "trapezoidal" else "hermite-simpson",
        control_midpoints="interpolated" if case == "free-time" else "free",
        compile="off",  # the reference expands the NLP's SX graph (compiled kernels: below)
    )
    collocation = Collocation(problem, options)
    derivatives = collocation._custom_derivatives
    assert derivatives is not None
    rng = np.random.default_rng(7)
    for _ in range(3):
        w = rng.uniform(0.2, 0.9, collocation.variable_count)
        lam = rng.standard_normal(collocation.constraint_count)
        sigma = float(rng.uniform(0.5, 2.0))
        jacobian = np.array(derivatives["jac_g"](w, [])[1])
        hessian = np.array(derivatives["hess_lag"](w, [], sigma, lam))
        reference_jacobian, reference_hessian = _expanded_derivatives(collocation, w, sigma, lam)
        assert np.abs(jacobian - reference_jacobian).max() <= 1e-12 * max(
            1.0, np.abs(reference_jacobian).max()
        )
        assert np.abs(hessian - reference_hessian).max() <= 1e-12 * max(
            1.0, np.abs(reference_hessian).max()
        )


def test_per_point_and_expanded_derivatives_reach_the_same_optimum():
    """Same NLP, two derivative routes: the same optimum (IPOPT's path may differ slightly)."""
    problem = _bilinear_free_time_problem()
    solutions = [
        solve(
            problem,
            CollocationOptions(
                mesh_intervals=15, control_midpoints="interpolated", derivatives=mode
            ),
        )
        for mode in ("per-point", "expanded")
    ]
    assert all(s.success for s in solutions)
    assert solutions[0].objective == pytest.approx(solutions[1].objective, rel=1e-8)
    assert solutions[0].final_time == pytest.approx(solutions[1].final_time, rel=1e-6)


# --------------------------------------------------------------------------- compiled kernels
def _nlp_derivatives_at(collocation, seed=0):
    """jac_g and hess_lag of a collocation's NLP at a seeded random point and multipliers."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(-1, 1, collocation.variable_count)
    lam = rng.uniform(-1, 1, collocation.constraint_count)
    derivatives = collocation._custom_derivatives
    g, jacobian = derivatives["jac_g"](w, [])
    (hessian,) = [derivatives["hess_lag"](w, [], 1.0, lam)]
    return [np.array(g), np.array(jacobian.full()), np.array(hessian.full())]


def test_compiled_kernels_agree_with_the_virtual_machine_to_1e_12(tmp_path, monkeypatch):
    """The per-point kernels compiled to C (gcc -O1) give the same NLP derivatives as CasADi's
    virtual machine (relative 1e-12) and the same solution; a second build reuses the library
    (same fingerprint), a changed problem gets another one."""
    monkeypatch.setenv("TFSWING_CACHE_DIR", str(tmp_path))
    from tfcli.ocp.compiled import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler on this machine (the fallback is tested below)")
    options = CollocationOptions(mesh_intervals=30)
    compiled = Collocation(pendulum(), options)
    interpreted = Collocation(pendulum(), CollocationOptions(mesh_intervals=30, compile="off"))
    assert compiled.compiled.compiled and not compiled.compiled.cached
    assert not interpreted.compiled.compiled and "compilation off" in interpreted.compiled.note
    for a, b in zip(_nlp_derivatives_at(compiled), _nlp_derivatives_at(interpreted)):
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b)))
    first, second = compiled.solve(), interpreted.solve()
    assert first.success and second.success and first.iterations == second.iterations
    assert first.objective == pytest.approx(second.objective, rel=1e-12)
    again = Collocation(pendulum(), options)
    assert again.compiled.cached and again.compiled.library == compiled.compiled.library
    other = Collocation(pendulum(gravity_over_length=2.0), options)
    assert other.compiled.library == compiled.compiled.library  # a parameter: same kernels
    changed = Collocation(
        double_integrator(regularization_weight=0.1), CollocationOptions(mesh_intervals=10)
    )
    assert changed.compiled.library != compiled.compiled.library
    assert len(list(tmp_path.glob("*.so"))) == 2


def test_without_a_compiler_the_virtual_machine_runs_and_says_so(tmp_path, monkeypatch):
    monkeypatch.setenv("TFSWING_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc, no cc
    monkeypatch.delenv("CC", raising=False)
    collocation = Collocation(pendulum(), CollocationOptions(mesh_intervals=20))
    assert not collocation.compiled.compiled
    assert "no C compiler" in collocation.compiled.note
    assert collocation.solve().success
    explicit = Collocation(
        pendulum(), CollocationOptions(mesh_intervals=20, compiler=str(tmp_path / "nocc"))
    )
    assert "no C compiler" in explicit.compiled.note and explicit.solve().success
    assert not list(tmp_path.glob("*.so"))


def test_no_cache_compiles_privately_and_a_broken_compiler_falls_back(tmp_path, monkeypatch):
    monkeypatch.setenv("TFSWING_CACHE_DIR", str(tmp_path / "cache"))
    from tfcli.ocp.compiled import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    private = Collocation(pendulum(), CollocationOptions(mesh_intervals=20, compile_cache=False))
    assert private.compiled.compiled and not private.compiled.cached
    assert not (tmp_path / "cache").exists()
    broken = tmp_path / "broken-cc"
    broken.write_text("#!/bin/sh\necho 'broken: cannot compile' >&2\nexit 1\n")
    broken.chmod(0o755)
    fallback = Collocation(pendulum(), CollocationOptions(mesh_intervals=20, compiler=str(broken)))
    assert not fallback.compiled.compiled
    assert "compilation failed: broken: cannot compile" in fallback.compiled.note
    assert fallback.solve().success


def test_gccs_memory_flags_only_for_gcc(monkeypatch):
    """GCC gets its garbage-collector parameters (lower peak memory of the first compile);
    clang, which may stand behind ``cc``, gets the plain flags; both are fingerprinted."""
    from tfcli.ocp import compiled

    monkeypatch.setitem(compiled._VERSIONS, "/x/gcc", "gcc (Debian 12.2.0-14) 12.2.0")
    monkeypatch.setitem(compiled._VERSIONS, "/x/cc", "Debian clang version 14.0.6")
    assert compiled.compiler_flags("/x/gcc") == compiled.FLAGS + compiled.GCC_MEMORY_FLAGS
    assert compiled.compiler_flags("/x/cc") == compiled.FLAGS
    assert compiled.FLAGS[0] == "-O1"
