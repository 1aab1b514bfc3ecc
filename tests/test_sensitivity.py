"""Parametric swing NLP and its sensitivities (issue 15 item 1; ``tfcli.ocp.sensitivity``).

On the code-built six-muscle development model of ``tests/data/moco_reference`` with targets
from its own forward simulation, at a reduced mesh (10 intervals): a perturbed problem solved
on the nominal NLP with its bounds is the rebuilt problem; the KKT sensitivities of the
optimal friction and of the minimum swing match finite differences of re-solves within 2 %;
the sampled interval covers the optimum of the true inputs at its stated rate; the
objectives table has every term and their optima differ as the costs say.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from development_model import reference

from tfcli.ocp import sensitivity, swing
from tfcli.ocp.friction import solve_fixed_friction
from tfcli.study import uncertainty

MESH = 10
RANGE = (0.0, 3.0)


@pytest.fixture(scope="module")
def model():
    return reference.development_model()


@pytest.fixture(scope="module")
def targets(model):
    return reference.simulated_targets(model)


@pytest.fixture(scope="module")
def settings():
    return swing.SwingSettings(mesh_intervals=MESH)


@pytest.fixture(scope="module")
def problem(model, targets, settings):
    return swing.SwingProblem(
        model,
        targets,
        settings,
        friction_range=RANGE,
        name="parametric",
        inputs=swing.NlpInputs(targets.duration_s),
    )


@pytest.fixture(scope="module")
def optimum(problem):
    found = problem.solve(label="nominal")
    assert found.converged, found.failure_reason()
    return uncertainty._polished(problem, found)


def _muscle(model, name):
    return next(m.parameters for m in model.muscles if m.name == name)


@pytest.fixture(scope="module")
def directions(model):
    """Seven inputs of every kind: Hill parameters (into the NLP functions, the toe-off tendon
    state), toe-off and heel-strike targets (bounds), the duration (the final time), the
    extension-velocity bound (a path bound)."""
    psoas, rectus, hamstrings = (
        _muscle(model, n) for n in ("psoas", "rectus_femoris", "hamstrings")
    )
    return [
        sensitivity.InputDirection(
            "F0 psoas",
            "N",
            0.05 * psoas.max_isometric_force_N,
            (("psoas", "max_isometric_force_N", 1.0),),
        ),
        sensitivity.InputDirection(
            "l0 rectus femoris",
            "m",
            0.05 * rectus.optimal_fiber_length_m,
            (("rectus_femoris", "optimal_fiber_length_m", 1.0),),
        ),
        sensitivity.InputDirection(
            "l_TS hamstrings",
            "m",
            0.02 * hamstrings.tendon_slack_length_m,
            (("hamstrings", "tendon_slack_length_m", 1.0),),
        ),
        sensitivity.InputDirection("duration", "s", 0.006, targets=(("duration_s", 1.0),)),
        sensitivity.InputDirection(
            "knee velocity at toe-off",
            "rad/s",
            0.1,
            targets=(("initial_knee_velocity_rad_s", 1.0),),
        ),
        sensitivity.InputDirection(
            "thigh angle at heel strike", "rad", 0.004, targets=(("terminal_thigh_rad", 1.0),)
        ),
        sensitivity.InputDirection(
            "largest knee extension velocity",
            "rad/s",
            0.3,
            targets=(("max_knee_extension_velocity_rad_s", 1.0),),
        ),
    ]


def test_the_parametric_nlp_has_the_plain_problems_optimum(model, targets, settings, optimum):
    plain = swing.SwingProblem(model, targets, settings, friction_range=RANGE).solve()
    assert plain.converged
    assert optimum.friction_Nm == pytest.approx(plain.friction_Nm, abs=2e-3)
    assert optimum.criterion == pytest.approx(plain.criterion, rel=1e-5)


def test_a_perturbed_problem_on_the_nominal_nlp_is_the_rebuilt_problem(
    problem, optimum, directions, settings
):
    """Every input moved by one SD (mixed signs): solved on the nominal NLP with its bounds
    (no rebuild) = the problem rebuilt from the perturbed model and targets without NlpInputs,
    interpreted (no compile), started from the nominal optimum's trajectory."""
    signs = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]
    moves = [(d, s * d.sd) for d, s in zip(directions, signs)]
    model, targets = sensitivity.perturb(problem.model, problem.targets, moves)
    assert _muscle(model, "psoas").max_isometric_force_N == pytest.approx(
        _muscle(problem.model, "psoas").max_isometric_force_N + directions[0].sd
    )
    on_nominal = sensitivity.solve_perturbed(
        problem, optimum, sensitivity.problem_like(problem, model, targets)
    ).result
    rebuilt = swing.SwingProblem(
        model, targets, replace(settings, compile="off"), friction_range=RANGE
    ).solve(swing.primal_guess(optimum.solution))
    assert on_nominal.converged and rebuilt.converged
    assert on_nominal.duration_s == pytest.approx(targets.duration_s, abs=1e-12)
    assert on_nominal.criterion == pytest.approx(rebuilt.criterion, rel=1e-5)
    assert on_nominal.friction_Nm == pytest.approx(rebuilt.friction_Nm, abs=5e-3)
    assert on_nominal.criterion != pytest.approx(optimum.criterion, rel=1e-3)  # it did move


def test_bounds_of_refuses_a_problem_of_another_layout(problem, model, targets, settings):
    plain = swing.SwingProblem(model, targets, settings, friction_range=RANGE)
    with pytest.raises(ValueError, match="layout and scales"):
        problem.collocation.bounds_of(plain.problem)


def _check(problem, optimum, directions, output, friction=None):
    found = sensitivity.parametric_sensitivities(problem, optimum, directions, output, "")
    assert found.note == ""
    sensitivity.check_against_finite_differences(
        problem, optimum, found, directions, [d.name for d in directions], 0.01, friction
    )
    return found


def test_the_friction_sensitivities_match_finite_differences_within_2_percent(
    problem, optimum, directions
):
    found = _check(problem, optimum, directions, "friction")
    largest = max(abs(e.derivative) * e.sd for e in found.inputs)
    for entry in found.inputs:
        if abs(entry.derivative) * entry.sd < 1e-3 * largest:
            # an inactive bound: no effect either way
            assert abs(entry.forward_difference) * entry.sd < 2e-3 * largest, entry
            continue
        assert entry.check == "agrees", (entry.input, entry.derivative, entry.relative_differences)
        assert max(entry.relative_differences) <= 0.02
    assert found.most_sensitive is not None and found.linearised_sd > 0


def test_the_minimum_swing_sensitivities_match_finite_differences_within_2_percent(
    model, targets, settings, problem, optimum, directions
):
    friction = 1.2
    normal, _ = solve_fixed_friction(problem, friction, optimum)
    fast = swing.SwingProblem(
        model,
        targets,
        settings,
        friction_range=(friction, friction),
        free_duration=True,
        name="parametric_min_swing",
        inputs=problem.inputs,
    )
    first = swing.primal_guess(normal.solution)
    first.parameters[swing.TIME_SCALE] = 1.0
    fastest = fast.multistart(1, 0, friction=friction, first_guess=first).best
    assert fastest is not None and fastest.duration_s < targets.duration_s
    fastest = uncertainty._polished(fast, fastest, friction)
    chosen = [d for d in directions if d.name != "largest knee extension velocity"][:4]
    found = _check(fast, fastest, chosen, "duration", friction)
    for entry in found.inputs:
        assert entry.check == "agrees", (entry.input, entry.derivative, entry.relative_differences)


@pytest.mark.slow
def test_the_sampled_interval_covers_the_optimum_of_the_true_inputs_at_its_rate(
    problem, optimum, directions
):
    """A synthetic subject with a known input distribution: the true inputs are the nominal
    ones; each repetition 'measures' them with an error drawn from the distribution (the fit's
    and the trials' error), samples around that estimate and asks whether the 5–95 % interval
    contains the true optimum. The stated rate is 90 %; with 8 samples a 5–95 % percentile
    interval covers about 7/9 of its population (order statistics), so 8 repetitions must
    cover at least 5 (binomial: 3 % chance below that at 78 %)."""
    chosen = directions[:5]
    sds = np.array([d.sd for d in chosen])
    inputs = uncertainty.UncertainInputs(
        directions=chosen,
        covariance=np.diag(sds**2),
        fit_factor=np.diag(sds),
        own_sd=np.zeros(0),
        target_factor=np.zeros((0, 0)),
        amount_bounds=[(-math.inf, math.inf)] * len(chosen),
        sources={"fit": "synthetic", "targets": "synthetic"},
    )
    rng = np.random.default_rng(15)
    truth = optimum.friction_Nm
    covered, widths = 0, []
    for _ in range(8):
        error = inputs.sample(1, rng)[0]
        model, targets = sensitivity.perturb(problem.model, problem.targets, zip(chosen, error))
        estimated = sensitivity.problem_like(problem, model, targets)
        estimate = sensitivity.solve_perturbed(problem, optimum, estimated).result
        assert estimate.converged
        # the samples: the estimate's inputs plus the distribution, on the nominal NLP
        records = uncertainty.sample_optima(
            problem, estimate, inputs, 8, rng, workers=1, centre=error
        )
        frictions = [r.friction_Nm for r in records if r.friction_converged]
        assert len(frictions) >= 7
        interval = uncertainty.Interval.of(frictions)
        widths.append(interval.high - interval.low)
        covered += interval.low <= truth <= interval.high
    assert covered >= 5, (covered, widths)
    assert min(widths) > 0


@pytest.mark.slow
def test_the_objectives_table_has_every_term_and_their_optima_differ_as_the_costs_say(
    model, targets
):
    from tfcli.study.objectives import OBJECTIVES, objective_optima

    names = tuple(name for name, _, _ in OBJECTIVES)
    results = objective_optima(
        model,
        targets,
        names,
        friction_range=RANGE,
        sweep_points=7,
        starts=1,
        mesh=MESH,
        sweep_workers=1,
    )
    assert [r.name for r in results] == list(names)
    optima, widths, curves = {}, {}, {}
    for entry in results:
        result = entry.result
        assert result.converged and result.band_1pct_Nm is not None, entry.name
        criterion = result.optimum.criterion
        sweep = [p for p in result.sweep if p.kind == "sweep" and p.feasible]
        # each optimum minimises its own cost (the sweep never undercuts it)
        assert all(p.criterion >= criterion * (1 - 1e-5) for p in sweep), entry.name
        # and only its own: the optimum reported is for the term it names
        terms = result.optimum.solution.term_weights
        assert terms[entry.name] == 1.0
        assert all(w == 0.0 for k, w in terms.items() if k in names and k != entry.name)
        optima[entry.name] = result.optimum.friction_Nm
        widths[entry.name] = result.band_1pct_Nm[1] - result.band_1pct_Nm[0]
        curves[entry.name] = {p.friction_Nm: p.criterion / criterion for p in sweep}
    # the costs that penalise high activations more (a³ > a² > the energies' ~linear terms)
    # rise faster away from the optimum: narrower bands, a steeper rise at low friction
    assert widths["fatigue"] < widths["activation_effort"] < widths["metabolic"]
    lowest = min(set.intersection(*(set(curve) for curve in curves.values())))
    rise = {name: curve[lowest] for name, curve in curves.items()}
    assert rise["fatigue"] > rise["activation_effort"] > rise["metabolic"] > 1.01
    assert max(optima.values()) - min(optima.values()) > 0.05
    # the two energy models agree within each other's band
    umberger = next(r for r in results if r.name == "metabolic_umberger").result
    low, high = umberger.band_1pct_Nm
    assert low <= optima["metabolic"] <= high


def test_a_sample_whose_model_cannot_make_the_swing_is_rejected_not_counted_as_a_failure(
    problem, optimum, model
):
    """The rectus femoris with 30 % of its optimal fibre length cannot stretch through the
    measured knee flexion (TF02's failing samples had it at the fit's lower bound): IPOPT
    finds the free-friction problem infeasible after the warm start failed, so the sample is
    'infeasible' and no minimum swing is solved for it. At 50 % the same model still makes
    the swing."""
    length = _muscle(model, "rectus_femoris").optimal_fiber_length_m
    direction = sensitivity.InputDirection(
        "l0 rectus femoris",
        "m",
        0.05 * length,
        (("rectus_femoris", "optimal_fiber_length_m", 1.0),),
    )
    records = {
        share: uncertainty._solve_sample(
            problem,
            optimum,
            problem,
            optimum,
            1.0,
            [direction],
            0,
            np.array([-(1 - share) * length]),
        )
        for share in (0.5, 0.3)
    }
    assert records[0.5].friction_converged and records[0.5].status != "infeasible"
    rejected = records[0.3]
    assert rejected.status == "infeasible", rejected.note
    assert rejected.friction_attempts == 2 and "Infeasible" in rejected.note
    assert rejected.min_swing_attempts == 0 and math.isnan(rejected.min_swing_s)
