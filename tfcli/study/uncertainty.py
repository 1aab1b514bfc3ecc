"""``recommend``: the optimal knee friction and the minimum swing with their uncertainty.

Issue 15 item 1, a workflow of a case (no click, no writing). What is uncertain:

- **the fitted Hill parameters** — the fit's parameter vector θ (``muscles.yaml`` of the case:
  ``uncertainty.covariance`` over ``parameter_names``, from the bootstrap samples when the fit
  ran them), its correlations kept and each variance scaled to the SD the fit reports (the
  larger of the Gauss–Newton SD and the bootstrap's root mean squared error); θ maps onto the
  muscles exactly (F0 = σ·PCSA, l0 = s·l0_ref, free lengths themselves), and where a muscle's
  reported SD exceeds what θ gives it (its own reference length, ±10 % in the fit's
  bootstrap) the rest is an independent input of that muscle. Pinned muscles are not uncertain.
- **the measured targets** — the toe-off states (hip, knee angle and velocity), the heel-strike
  states (thigh, shank angle and velocity), the swing duration and the largest knee extension
  velocity of each normal-speed swing: their trial-to-trial covariance (n swings, ddof 1).

**Seeded Monte-Carlo sampling, warm-started from the nominal optimum** (not sigma points): θ
from N(θ̂, C), each muscle's own part from N(0, s²), the targets as ȳ + Σ_j ξ_j (y_j − ȳ)/√(n − 1)
with ξ ~ N(0, I_n) — a Gaussian with the swings' sample covariance (n − 1 directions:
combinations of the measured swings, never an unmeasured pattern of states) — all truncated
to the fit's bounds (redrawn, not clipped). Each sample is the nominal NLP with that sample's
bounds (``NlpInputs``, ``tfcli.ocp.sensitivity``), solved warm for the free-friction optimum
and for the minimum swing at the subject's friction setting, and re-simulated with the
sample's own model. A sample whose free-friction problem fails from the warm start and which
IPOPT then finds infeasible from the cold start is **rejected**: its model cannot perform the
swing the subject was measured making, at any friction, so the measurement rules its inputs
out (the intervals are conditional on the measured swing — the information a fit of
isometric curves alone lacks; TF02's undetermined rectus femoris fibre length is where this
bites). Rejected samples are counted apart from samples the solver failed on, which would
bias the intervals. Why not sigma points: 2n + 1 = 51 solves for TF01's 25 inputs would exceed
the time bar, the optimum has kinks where constraints become active (a quadratic fit through
sigma points smooths them out), and a sample with no converged swing is information (counted
and reported) that a sigma point cannot give; the Monte-Carlo interval's own sampling error is
stated instead. Samples run on two processes (a forked child shares the built NLP).

**Reported**: the nominal optimum and its 1 % band (root finding on the fixed-friction
optima, ``band_by_root_finding``), the minimum swing; the 5–95 % interval and median of the
sampled optima, the share of samples whose optimal friction lies inside the nominal band,
the samples without a converged solution; per output the NLP sensitivity of every input
(``parametric_sensitivities``: the KKT system), its first-order SD, the most sensitive input
(largest |∂/∂input| × SD) checked against central differences of re-solves.
"""

from __future__ import annotations

import math
import os
import resource
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tfcli.errors import ComputationError, InputError, Problem
from tfcli.study.case import FITTED, SubjectCase

DEFAULT_SAMPLES = 16
DEFAULT_STARTS = 2
INTERVAL = (0.05, 0.95)
FRICTION_RANGE_NM = (0.0, 5.0)
# finite-difference check of the most sensitive input: re-solves at ±h, h = this × its SD
CHECK_STEP_FRACTION = 0.01
CHECK_TOLERANCE = 0.02  # the NLP sensitivity agrees with the re-solves within 2 %
# a muscle's own uncertain part is an input only when it adds this share to the muscle's SD
OWN_PART_MIN_SHARE = 0.1
# a sampled Hill parameter never drops below this share of its nominal value
MIN_VALUE_SHARE = 0.3
# a draw outside the bounds is drawn again at most this many times (then clipped)
TRUNCATION_ROUNDS = 100
# the status of a sample the measured swing rules out (module docstring)
INFEASIBLE = "infeasible"

# the measured targets: (SwingTargets field, label, unit, per-swing value)
TARGETS = (
    ("duration_s", "swing duration", "s", lambda s: s.duration_s),
    ("initial_hip_rad", "hip flexion at toe-off", "rad", lambda s: s.curves["hip_flexion_rad"][0]),
    (
        "initial_knee_rad",
        "knee flexion at toe-off",
        "rad",
        lambda s: s.curves["knee_flexion_rad"][0],
    ),
    (
        "initial_hip_velocity_rad_s",
        "hip flexion velocity at toe-off",
        "rad/s",
        lambda s: s.curves["hip_velocity_rad_s"][0],
    ),
    (
        "initial_knee_velocity_rad_s",
        "knee flexion velocity at toe-off",
        "rad/s",
        lambda s: s.curves["knee_velocity_rad_s"][0],
    ),
    (
        "terminal_thigh_rad",
        "thigh angle at heel strike",
        "rad",
        lambda s: s.terminal_value("thigh_angle_rad"),
    ),
    (
        "terminal_shank_rad",
        "shank angle at heel strike",
        "rad",
        lambda s: s.terminal_value("shank_angle_rad"),
    ),
    (
        "terminal_thigh_velocity_rad_s",
        "thigh angular velocity at heel strike",
        "rad/s",
        lambda s: s.terminal_value("thigh_velocity_rad_s"),
    ),
    (
        "terminal_shank_velocity_rad_s",
        "shank angular velocity at heel strike",
        "rad/s",
        lambda s: s.terminal_value("shank_velocity_rad_s"),
    ),
    (
        "max_knee_extension_velocity_rad_s",
        "largest knee extension velocity",
        "rad/s",
        lambda s: s.max_knee_extension_velocity_rad_s,
    ),
)

# fit parameter name (prefix) → the Hill parameter it moves, and whether it scales it
_FIT_KINDS = (
    ("specific_tension_N_per_cm2", "max_isometric_force_N", True),
    ("optimal_fiber_length_scale", "optimal_fiber_length_m", True),
    ("tendon_slack_length_scale", "tendon_slack_length_m", True),
    ("optimal_fiber_length_m[", "optimal_fiber_length_m", False),
    ("tendon_slack_length_m[", "tendon_slack_length_m", False),
)


# =============================================================================== inputs
@dataclass
class UncertainInputs:
    """The uncertain inputs of a case and their joint distribution (module docstring).

    ``directions``: one ``InputDirection`` per input (fit parameters, muscles' own parts,
    targets), in the order of ``covariance`` (of the input amounts, about the nominal values).
    Sampling: the fit block from ``fit_factor`` (C = FFᵀ), the own parts independent, the
    targets from ``target_factor`` (one column per measured swing), the whole truncated to
    ``amount_bounds`` (``sample``).
    """

    directions: list[Any]
    covariance: np.ndarray
    fit_factor: np.ndarray
    own_sd: np.ndarray
    target_factor: np.ndarray
    amount_bounds: list[tuple[float, float]]
    sources: dict[str, str]
    notes: list[str] = field(default_factory=list)

    @property
    def counts(self) -> tuple[int, int, int]:
        """(fit parameters, muscles' own parts, targets)."""
        return self.fit_factor.shape[0], self.own_sd.size, self.target_factor.shape[0]

    def sample(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` draws of the input amounts (count × inputs), seeded by ``rng``: the joint
        Gaussian truncated to ``amount_bounds`` — a draw with any amount outside its bounds is
        drawn again (``TRUNCATION_ROUNDS`` rounds at most, then clipped). Clipping instead
        would pile the Gaussian's tail onto the bound: a fit parameter 0.62 of its SDs above
        its lower bound (TF02's rectus femoris fibre length, 2.4 cm there) would sit exactly
        at it in 27 % of the samples."""
        low = np.array([b[0] for b in self.amount_bounds])
        high = np.array([b[1] for b in self.amount_bounds])
        draws = self._gaussian(count, rng)
        for _ in range(TRUNCATION_ROUNDS):
            outside = np.nonzero(np.any((draws < low) | (draws > high), axis=1))[0]
            if outside.size == 0:
                break
            draws[outside] = self._gaussian(outside.size, rng)
        return np.clip(draws, low, high)

    def _gaussian(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` draws of the untruncated joint Gaussian (class docstring)."""
        k, e, t = self.counts
        draws = np.zeros((count, k + e + t))
        if k:
            draws[:, :k] = (
                rng.standard_normal((count, self.fit_factor.shape[1])) @ self.fit_factor.T
            )
        if e:
            draws[:, k : k + e] = rng.standard_normal((count, e)) * self.own_sd
        if t:
            columns = self.target_factor.shape[1]
            draws[:, k + e :] = rng.standard_normal((count, columns)) @ self.target_factor.T
        return draws


def _psd_factor(matrix: np.ndarray) -> np.ndarray:
    """F with F Fᵀ = matrix (symmetric positive semi-definite; negative round-off dropped)."""
    if matrix.size == 0:
        return np.zeros((0, 0))
    values, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    return vectors * np.sqrt(np.clip(values, 0.0, None))


def fit_inputs(case: SubjectCase, model) -> tuple[list, np.ndarray, list, np.ndarray, list, str]:
    """The fit's inputs of ``case``: (θ directions, their covariance, own-part directions, their
    SDs, amount bounds of both, source line). Empty when no muscle's values were fitted."""
    from tfcli.io.fitted import read_document
    from tfcli.ocp.sensitivity import InputDirection

    choice = case.parameters
    fitted = [name for name, source in choice.sources.items() if source == FITTED]
    if not fitted or choice.file is None or not Path(choice.file).is_file():
        return [], np.zeros((0, 0)), [], np.zeros(0), [], f"no fitted values ({choice.origin})"
    document = read_document(Path(choice.file))
    block = document.get("uncertainty") or {}
    names = list(block.get("parameter_names") or [])
    covariance = np.array(block.get("covariance") or np.zeros((0, 0)), dtype=float)
    entries = {p["name"]: p for p in document.get("parameters") or []}
    muscles = document.get("muscles") or {}
    if not names or covariance.shape != (len(names), len(names)):
        return [], np.zeros((0, 0)), [], np.zeros(0), [], f"{choice.file}: no parameter covariance"
    covariance = np.nan_to_num(covariance)
    values = {m.name: m.parameters for m in model.muscles}
    directions, reported, bounds = [], [], []
    for k, name in enumerate(names):
        entry = entries.get(name, {})
        kind = next((k_ for k_ in _FIT_KINDS if name.startswith(k_[0])), None)
        if kind is None:
            raise ComputationError(f"{choice.file}: fit parameter {name!r} of an unknown kind")
        _, key, scaled = kind
        estimate = float(entry.get("value", math.nan))
        coefficients = []
        for muscle in entry.get("muscles") or []:
            if muscle not in fitted or muscle not in values:
                continue
            value = float(getattr(values[muscle], key))
            coefficients.append((muscle, key, value / estimate if scaled else 1.0))
        sd = entry.get("uncertainty")
        sd = (
            float(sd)
            if sd is not None and math.isfinite(float(sd))
            else math.sqrt(max(covariance[k, k], 0.0))
        )
        reported.append(sd)
        low, high = entry.get("bounds") or (-math.inf, math.inf)
        bounds.append((float(low) - estimate, float(high) - estimate))
        unit = entry.get("unit") or "-"
        directions.append(
            InputDirection(f"fit: {name}", unit, sd, tuple(coefficients), kind="fit parameter")
        )
    # the fit's correlations, each variance scaled to the reported SD
    own_sd = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    ratio = np.where(own_sd > 0, np.array(reported) / np.where(own_sd > 0, own_sd, 1.0), 0.0)
    scaled = covariance * np.outer(ratio, ratio)
    scaled[np.diag_indices_from(scaled)] = np.array(reported) ** 2
    # each muscle's own part: what its reported SD has beyond what θ gives it
    own_directions, own_sds = [], []
    for muscle in fitted:
        reported_muscle = (muscles.get(muscle) or {}).get("uncertainty") or {}
        for key in ("max_isometric_force_N", "optimal_fiber_length_m", "tendon_slack_length_m"):
            sd = reported_muscle.get(key)
            if sd is None or not math.isfinite(float(sd)) or float(sd) <= 0:
                continue
            row = np.array(
                [
                    next((c for m, f, c in d.muscles if m == muscle and f == key), 0.0)
                    for d in directions
                ]
            )
            mapped = float(row @ scaled @ row)
            extra = float(sd) ** 2 - mapped
            if extra <= OWN_PART_MIN_SHARE * float(sd) ** 2:
                continue
            value = float(getattr(values[muscle], key))
            unit = "N" if key == "max_isometric_force_N" else "m"
            own_directions.append(
                InputDirection(
                    f"own {key} of {muscle}",
                    unit,
                    math.sqrt(extra),
                    ((muscle, key, 1.0),),
                    kind="muscle (own part)",
                )
            )
            own_sds.append(math.sqrt(extra))
            bounds.append((-(1.0 - MIN_VALUE_SHARE) * value, math.inf))
    source = (
        f"{choice.file}: covariance of {len(names)} fit parameters"
        f" ({block.get('covariance_source', 'unknown')}), scaled to the reported SDs"
    )
    return directions, scaled, own_directions, np.array(own_sds), bounds, source


def target_inputs(kinematics) -> tuple[list, np.ndarray, str]:
    """The measured targets as inputs: (directions, factor D with the sample covariance D Dᵀ,
    source line); no directions with fewer than two swings."""
    from tfcli.ocp.sensitivity import InputDirection

    swings = list(kinematics.swings)
    if len(swings) < 2:
        return [], np.zeros((0, 0)), f"{len(swings)} swing: no trial-to-trial spread"
    values = np.array([[float(value(s)) for *_, value in TARGETS] for s in swings])
    deviations = values - values.mean(axis=0)
    factor = deviations.T / math.sqrt(len(swings) - 1)
    sds = values.std(axis=0, ddof=1)
    directions = [
        InputDirection(label, unit, float(sd), targets=((key, 1.0),), kind="measured target")
        for (key, label, unit, _), sd in zip(TARGETS, sds)
    ]
    trials = ", ".join(kinematics.trials_used)
    return directions, factor, f"trial-to-trial covariance of {len(swings)} swings ({trials})"


def uncertain_inputs(case: SubjectCase, prepared) -> UncertainInputs:
    """Every uncertain input of the prepared case and their joint distribution."""
    fit, fit_covariance, own, own_sd, bounds, fit_source = fit_inputs(case, prepared.model)
    targets, target_factor, target_source = target_inputs(prepared.kinematics)
    directions = fit + own + targets
    size = len(directions)
    covariance = np.zeros((size, size))
    k, e = len(fit), len(own)
    covariance[:k, :k] = fit_covariance
    covariance[k : k + e, k : k + e] = np.diag(own_sd**2)
    covariance[k + e :, k + e :] = target_factor @ target_factor.T
    notes = []
    if not fit:
        notes.append(f"Hill parameters not sampled: {fit_source}")
    if not targets:
        notes.append(f"targets not sampled: {target_source}")
    return UncertainInputs(
        directions,
        covariance,
        _psd_factor(fit_covariance),
        own_sd,
        target_factor,
        bounds + [(-math.inf, math.inf)] * len(targets),
        {"fit": fit_source, "targets": target_source},
        notes,
    )


# =============================================================================== samples
@dataclass
class SampleRecord:
    """One sample: its input amounts and the two optima (NaN where none converged)."""

    index: int
    amounts: np.ndarray
    # "converged" | "partly converged" | "not converged" | "infeasible" | "invalid inputs"
    status: str
    friction_Nm: float = math.nan
    criterion: float = math.nan
    energy_J: float = math.nan
    friction_converged: bool = False
    friction_iterations: int = 0
    friction_attempts: int = 0
    min_swing_s: float = math.nan
    min_swing_converged: bool = False
    min_swing_iterations: int = 0
    min_swing_attempts: int = 0
    cpu_s: float = 0.0
    note: str = ""
    process_id: int = 0  # the process that solved it (the command's or its sampling worker)


def _solve_sample(problem, optimum, fast, fastest, friction_Nm, directions, index, amounts):
    """Both optima of one sample (the picklable record the sampling workers return)."""
    from tfcli.ocp.sensitivity import perturb, problem_like, solve_perturbed

    clock = time.process_time()
    record = SampleRecord(index, amounts, "not converged", process_id=os.getpid())
    try:
        model, targets = perturb(problem.model, problem.targets, list(zip(directions, amounts)))
        perturbed = problem_like(problem, model, targets)
        perturbed_fast = problem_like(fast, model, targets) if fast is not None else None
    except (ValueError, InputError, ComputationError) as error:  # e.g. a terminal state out
        # of the model's range, a device state the toe-off integration cannot reach
        record.status = "invalid inputs"
        record.note = str(error)[:300]
        return record
    solved = solve_perturbed(problem, optimum, perturbed, label=f"sample {index + 1}")
    result = solved.result
    record.friction_converged = result.converged
    record.friction_iterations, record.friction_attempts = solved.iterations, solved.attempts
    if result.converged:
        record.friction_Nm, record.criterion = result.friction_Nm, result.criterion
        record.energy_J = result.energy_J
    else:
        record.note = f"friction: {result.failure_reason()}"
        if "Infeasible" in result.solution.return_status:
            # the warm start failed and the cold one ended infeasible: this sample's model
            # cannot perform the measured swing at any friction — the measurement rules it
            # out, for the minimum swing as well
            record.status = INFEASIBLE
            record.cpu_s = time.process_time() - clock
            return record
    if perturbed_fast is not None:
        solved = solve_perturbed(
            fast, fastest, perturbed_fast, friction=friction_Nm, label=f"sample {index + 1}"
        )
        record.min_swing_converged = solved.result.converged
        record.min_swing_iterations = solved.iterations
        record.min_swing_attempts = solved.attempts
        if solved.result.converged:
            record.min_swing_s = solved.result.duration_s
        else:
            record.note += f"{'; ' if record.note else ''}min swing: "
            record.note += solved.result.failure_reason()
    both = record.friction_converged and (perturbed_fast is None or record.min_swing_converged)
    either = record.friction_converged or record.min_swing_converged
    record.status = "converged" if both else ("partly converged" if either else "not converged")
    record.cpu_s = time.process_time() - clock
    return record


def sample_optima(problem, optimum, inputs, count, rng, **options) -> list[SampleRecord]:
    """``start_samples`` and at once ``finish``: the samples' records in order."""
    return start_samples(problem, optimum, inputs, count, rng, **options).finish()


def start_samples(
    problem,
    optimum,
    inputs: UncertainInputs,
    count: int,
    rng: np.random.Generator,
    *,
    fast=None,
    fastest=None,
    friction_Nm: float | None = None,
    workers: int = 1,
    centre: np.ndarray | None = None,
    progress=None,
):
    """``count`` samples of ``inputs`` (``rng``), each solved on the nominal NLP of ``problem``
    warm from ``optimum`` (free friction) and, with ``fast``/``fastest``, of the minimum-time
    problem at ``friction_Nm``; with ``workers`` ≥ 2 a forked child starts on them at once
    (``tfcli.ocp.sensitivity.SharedWork``: ``finish()`` joins in and returns the records).
    ``centre``: input amounts the samples are drawn around (default the nominal inputs)."""
    from tfcli.ocp.sensitivity import SharedWork
    from tfcli.ocp.swing import as_reporter

    report = as_reporter(progress)
    directions = inputs.directions
    draws = inputs.sample(count, rng) if directions else np.zeros((count, 0))
    if centre is not None:
        draws = draws + np.asarray(centre, dtype=float)
    done = [0]

    def on_result(index, record):
        done[0] += 1
        report(
            f"sample {done[0]}/{count}: friction {record.friction_Nm:.3f} N·m, min swing"
            f" {record.min_swing_s:.3f} s — {record.status}",
            "sample",
            done[0],
            count,
            converged=record.status == "converged",
        )

    def solve(item):
        index, amounts = item
        return _solve_sample(
            problem, optimum, fast, fastest, friction_Nm, directions, index, amounts
        )

    return SharedWork(solve, list(enumerate(draws)), workers, on_result=on_result)


@dataclass
class Interval:
    """Percentile interval of the converged samples' optima (``INTERVAL``), with the median."""

    low: float
    median: float
    high: float
    samples: int
    percentiles: tuple[float, float] = INTERVAL

    @staticmethod
    def of(values, percentiles=INTERVAL) -> "Interval | None":
        data = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
        if data.size < 2:
            return None
        low, median, high = np.quantile(data, [percentiles[0], 0.5, percentiles[1]])
        return Interval(float(low), float(median), float(high), int(data.size), percentiles)


# =============================================================================== the workflow
@dataclass
class RecommendationStudy:
    """``recommend`` of one case: the nominal optima, the samples, the intervals and the
    sensitivities (module docstring)."""

    prepared: Any
    settings: Any
    inputs: UncertainInputs
    samples_requested: int
    seed: int
    optimum: Any  # nominal free-friction SwingSolution
    multistart: Any
    band: Any  # ocp.sensitivity.BandSearch
    min_swing: Any  # nominal minimum-time SwingSolution (at the friction setting)
    min_swing_friction_Nm: float
    records: list[SampleRecord]
    friction_interval: Interval | None
    min_swing_interval: Interval | None
    share_in_band: float | None
    friction_sensitivity: Any  # ocp.sensitivity.OutputSensitivities
    min_swing_sensitivity: Any
    cpu_s: float  # this process and its sampling worker
    wall_s: float
    notes: list[str] = field(default_factory=list)
    cpu_own_s: float = math.nan  # this process alone (≈ the wall time on an idle 2-core machine)
    stage_cpu_s: dict[str, float] = field(default_factory=dict)  # this process, per stage

    @property
    def rejected_samples(self) -> int:
        """Samples the measured swing rules out (status ``INFEASIBLE``, module docstring)."""
        return sum(1 for r in self.records if r.status == INFEASIBLE)

    @property
    def converged(self) -> bool:
        """The nominal optimum converged (IPOPT and re-simulation)."""
        return self.optimum is not None and self.optimum.converged


def _cpu_seconds(children: bool = True) -> float:
    """CPU time of this process and (``children``) of its finished children [s]."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    total = own.ru_utime + own.ru_stime
    if children:
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        total += usage.ru_utime + usage.ru_stime
    return total


def check_options(samples: int, starts: int, mesh: int) -> None:
    """The recommend options, checked before anything is loaded (InputError, exit 2)."""
    from tfcli.study.swing import swing_settings

    problems = []
    if samples < 0:
        problems.append(Problem("--samples", "", str(samples), "0 (no sampling) or more", "range"))
    if starts < 1:
        problems.append(Problem("--starts", "", str(starts), "at least 1", "range"))
    if problems:
        raise InputError(problems)
    swing_settings(mesh)


def recommend(
    case: SubjectCase,
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    mesh: int = 30,
    starts: int = DEFAULT_STARTS,
    cache: bool = True,
    workers: int | None = None,
    min_swing: bool = True,
    progress=None,
) -> RecommendationStudy:
    """The recommendation of ``case`` with its uncertainty (module docstring). ``workers``:
    processes for the samples (default 2 on a machine with 2 cores or more); ``min_swing``
    False leaves the minimum swing out (the friction only). Raises ``ComputationError`` when
    the nominal optimum does not converge."""
    from tfcli.ocp import sensitivity
    from tfcli.ocp.friction import sweep_workers_default
    from tfcli.ocp.swing import (
        TIME_SCALE,
        NlpInputs,
        SwingProblem,
        as_reporter,
        multistart_of,
        primal_guess,
    )
    from tfcli.study.swing import prepare_swing, swing_settings

    check_options(samples, starts, mesh)
    clock, cpu, own = time.perf_counter(), _cpu_seconds(), _cpu_seconds(children=False)
    report = as_reporter(progress)
    settings = swing_settings(mesh, cache=cache)
    stages: dict[str, float] = {}
    stage = [time.process_time()]

    def lap(name: str) -> None:
        """CPU time of this process since the previous lap, under ``name``."""
        now = time.process_time()
        stages[name] = stages.get(name, 0.0) + now - stage[0]
        stage[0] = now

    prepared = prepare_swing(case)
    inputs = uncertain_inputs(case, prepared)
    model, targets = prepared.model, prepared.targets
    nlp = NlpInputs(targets.duration_s)
    problem = SwingProblem(
        model, targets, settings, friction_range=FRICTION_RANGE_NM, name="recommend", inputs=nlp
    )
    size = problem.size()
    report(
        f"NLP built: {size['variables']} variables, {size['constraints']} constraints,"
        f" {problem.functions_note}",
        "build",
    )
    parallel = sweep_workers_default() if workers is None else int(workers)
    multistart = problem.multistart(starts, seed, progress=report, label="start", workers=parallel)
    optimum = multistart.best
    if optimum is None:
        reasons = [
            f"start {i + 1}: {s.failure_reason()}" for i, s in enumerate(multistart.solutions)
        ]
        raise ComputationError(
            f"{case.id}: recommend: the nominal friction optimum did not converge — no result. "
            + "; ".join(reasons)
        )
    optimum = _polished(problem, optimum)
    notes = list(inputs.notes)

    friction_setting = float(model.default_friction_Nm)
    fast = fastest = None
    lap("prepare, build, nominal friction optimum")
    if min_swing:
        report(f"minimum swing at the friction setting {friction_setting:g} N·m", "min-swing")
        fast = SwingProblem(
            model,
            targets,
            settings,
            friction_range=(friction_setting, friction_setting),
            free_duration=True,
            name="recommend_min_swing",
            inputs=nlp,
        )
        # two starts on both cores: the free-friction optimum's trajectory and the default
        # guess. Neither alone finds the shortest swing on both bundled amputees (TF01: 0.379
        # vs 0.411 s, TF02: 0.408 vs 0.399 s; tfswing min-swing finds 0.377 and 0.399 s)
        _ = fast.collocation  # built before a worker is forked (both share it)
        first = primal_guess(optimum.solution)
        if fast.scaled_base:
            first.parameters[TIME_SCALE] = 1.0
        fastest = multistart_of(
            fast.solve_starts(
                [first, fast.guess(friction=friction_setting)],
                friction_setting,
                report,
                "min-swing start",
                workers=parallel,
            ),
            seed,
        ).best
        if fastest is not None:
            fastest = _polished(fast, fastest, friction_setting)
        if fastest is None:
            notes.append("the nominal minimum swing did not converge: no minimum-swing interval")
            fast = None

    # the samples start in a forked worker now; this process joins in after the band and the
    # sensitivities (each takes the next sample: both finish together)
    sampling = start_samples(
        problem,
        optimum,
        inputs,
        samples,
        np.random.default_rng(seed),
        fast=fast,
        fastest=fastest,
        friction_Nm=friction_setting,
        workers=parallel,
        progress=report,
    )
    lap("nominal minimum swing")
    report("1 % band: fixed-friction solves outwards from the optimum", "band")
    band = sensitivity.band_by_root_finding(problem, optimum)
    if any(band.open_ends):
        notes.append("the 1 % band reaches the end of the friction range 0–5 N·m (open)")
    lap("1 % band")
    report("NLP sensitivities (KKT system) and their finite-difference check", "sensitivity")
    directions = inputs.directions
    friction_sensitivity = sensitivity.parametric_sensitivities(
        problem, optimum, directions, "friction", "N·m", inputs.covariance
    )
    _check_top(problem, optimum, friction_sensitivity, directions)
    min_swing_sensitivity = None
    if fast is not None:
        min_swing_sensitivity = sensitivity.parametric_sensitivities(
            fast, fastest, directions, "duration", "s", inputs.covariance
        )
        _check_top(fast, fastest, min_swing_sensitivity, directions, friction_setting)

    lap("sensitivities and their check")
    records = sampling.finish()
    lap("samples solved in this process")
    frictions = [r.friction_Nm for r in records if r.friction_converged]
    durations = [r.min_swing_s for r in records if r.min_swing_converged]
    low, high = band.band_Nm
    share = (
        float(np.mean([low - 1e-9 <= f <= high + 1e-9 for f in frictions])) if frictions else None
    )
    rejected = sum(1 for r in records if r.status == INFEASIBLE)
    failed = sum(1 for r in records if r.status not in ("converged", INFEASIBLE))
    if rejected:
        notes.append(
            f"{rejected} of {samples} samples rejected: with their fitted parameters and targets"
            " the model cannot perform the measured swing at any friction (the warm start"
            " failed, and IPOPT found the cold start infeasible); the intervals are those of"
            " the samples that can — the measured swing rules the others out"
        )
    if failed:
        notes.append(
            f"{failed} of {samples} samples without a converged solution (left out of the"
            " intervals; see the samples table)"
        )
    if samples and len(frictions) < 2:
        notes.append("fewer than 2 converged samples: no interval")
    return RecommendationStudy(
        prepared=prepared,
        settings=settings,
        inputs=inputs,
        samples_requested=samples,
        seed=seed,
        optimum=optimum,
        multistart=multistart,
        band=band,
        min_swing=fastest,
        min_swing_friction_Nm=friction_setting,
        records=records,
        friction_interval=Interval.of(frictions),
        min_swing_interval=Interval.of(durations),
        share_in_band=share,
        friction_sensitivity=friction_sensitivity,
        min_swing_sensitivity=min_swing_sensitivity,
        cpu_s=_cpu_seconds() - cpu,
        wall_s=time.perf_counter() - clock,
        notes=notes,
        cpu_own_s=_cpu_seconds(children=False) - own,
        stage_cpu_s=stages,
    )


def _polished(problem, solution, friction: float | None = None):
    """``solution`` re-solved warm to IPOPT tol ``TIGHT_TOLERANCE`` (the point the sensitivities
    are taken at and the samples start from); the original where that does not converge."""
    from tfcli.ocp.sensitivity import TIGHT_TOLERANCE
    from tfcli.ocp.swing import FRICTION

    values = {FRICTION: friction} if friction is not None else None
    tight = problem.collocation.solve(
        solution.solution, parameter_values=values, tolerance=TIGHT_TOLERANCE
    )
    polished = problem.evaluate(tight, label=f"{solution.label} (tol {TIGHT_TOLERANCE:g})")
    return polished if polished.converged else solution


def _check_top(problem, optimum, sensitivities, directions, friction=None) -> None:
    """The finite-difference check of the most sensitive input (in place)."""
    from tfcli.ocp.sensitivity import check_against_finite_differences

    top = sensitivities.most_sensitive
    if top is None or top.contribution == 0.0:
        return
    check_against_finite_differences(
        problem, optimum, sensitivities, directions, [top.input], CHECK_STEP_FRACTION, friction
    )
