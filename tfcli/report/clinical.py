"""The clinical page: what a prosthetist reads first (issue 15 items 3–5).

Page 1 of ``report.html``: who and which device; the recommendation in plain words with
its 1 % band, the place of the uncertainty interval and the caveats; whether the preferred
setting lies in the band; the shortest swing against the measured ones; a data-quality panel
(warnings, fit R², trials used, provenance); three figures drawn for the page from the files
the steps wrote (energy against friction with the settings tried and preferred, the optimal
against the measured swing ± 1 SD, the shortest against the measured swings).

The facts are read back from tfswing's own outputs (friction.yaml, friction_sweep.csv,
friction_trajectory.csv, min_swing.yaml, min_swing_trajectory.csv, kinematics.yaml,
kinematics.csv, muscles.yaml, recommendation.yaml, objectives.yaml) — only those a step of this
run reported as its outputs, so a file left over from an earlier run never speaks for a step
that failed now. recommendation.yaml (the recommend step) gives the sampled 5–95 % intervals of
the optimal friction and of the minimum swing, the share of samples in the 1 % band and the
most sensitive input, in plain words; objectives.yaml (the opt-in objectives step) gives the
small table "the optimum under other muscle costs" of page 2 (:func:`objectives_section`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Collection, Mapping, Sequence

import numpy as np
import yaml

from tfcli.report.findings import (
    FIT_R2_WARNING,
    min_swing_findings,
    preferred_setting_findings,
)
from tfcli.report.page import escape, facts_table, figure_data_uri, number, table
from tfcli.report.swing_figures import (
    energy_at,
    energy_curve_figure,
    min_swing_figure,
    swing_comparison_figure,
)

MEASURED_CURVES = ("hip_flexion_rad", "knee_flexion_rad")
UNCERTAINTY_PENDING = (
    "Uncertainty interval of the recommendation: not computed (the recommend step did not run:"
    " tfswing batch --steps …,recommend, or tfswing recommend). It comes from the fit's"
    " parameter uncertainty and the spread of the measured swings. The 1 % band is not a"
    " confidence interval: it says how flat the optimum is."
)


# ----------------------------------------------------------------------------- facts
@dataclass(frozen=True)
class Patient:
    """Who and which device (from subject.yaml, read by the batch)."""

    id: str
    amputee: bool
    side: str = ""
    sex: str | None = None
    age_years: float | None = None
    height_m: float | None = None
    mass_kg: float | None = None
    residual_length_m: float | None = None
    device: str | None = None
    friction_setting_Nm: float | None = None
    shank_foot_mass_kg: float | None = None
    tried_frictions_Nm: tuple[float, ...] = ()
    preferred_friction_Nm: float | None = None


def patient_from_subject(subject) -> Patient:
    """A :class:`Patient` from a loaded subject (``tfcli.core.subject.Subject``). The frictions
    tried are the trials' distinct ``knee_friction_Nm`` and ``prosthesis.tried_friction_Nm``;
    the setting shown is ``prosthesis.friction_Nm``."""
    body = subject.anthropometry
    prosthesis = subject.prosthesis
    tried = {
        float(spec.knee_friction_Nm)
        for spec in subject.trials
        if getattr(spec, "knee_friction_Nm", None) is not None
    }
    if prosthesis is not None:
        tried |= {float(value) for value in prosthesis.tried_friction_Nm}
    tried = sorted(tried)
    return Patient(
        id=subject.id,
        amputee=prosthesis is not None,
        side=body.side,
        sex=body.sex,
        age_years=body.age_years,
        height_m=body.height_m,
        mass_kg=body.mass_kg,
        residual_length_m=body.residual_length_m,
        device=prosthesis.device.template if prosthesis is not None else None,
        friction_setting_Nm=prosthesis.friction_Nm if prosthesis is not None else None,
        shank_foot_mass_kg=prosthesis.shank_foot_mass_kg if prosthesis is not None else None,
        tried_frictions_Nm=tuple(tried),
        preferred_friction_Nm=prosthesis.preferred_Nm if prosthesis is not None else None,
    )


@dataclass(frozen=True)
class FitFacts:
    """From muscles.yaml: how well the fitted muscles reproduce the dynamometer curves."""

    converged: bool
    r2: float | None
    rmse_Nm: float | None
    specific_tension_N_per_cm2: float | None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class KinematicsFacts:
    """From kinematics.yaml and kinematics.csv: the measured swings."""

    duration_s: float | None
    duration_sd_s: float | None
    swings: int
    trials_used: tuple[str, ...]
    trials_skipped: tuple[str, ...]  # "trial: reason"
    swings_skipped: tuple[str, ...]
    measured: dict[str, np.ndarray]  # time_s, hip/knee flexion mean and _sd [rad]
    provenance: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class FrictionFacts:
    """From friction.yaml, friction_sweep.csv and friction_trajectory.csv."""

    converged: bool
    optimal_Nm: float | None
    energy_J: float | None
    band_Nm: tuple[float, float] | None
    band_open: tuple[bool, bool]
    range_Nm: tuple[float, float] | None
    max_feasible_Nm: float | None
    energy_increase_at_max_feasible: float | None
    tried_Nm: tuple[float, ...]
    preferred_Nm: float | None
    interval_Nm: tuple[float, float] | None  # the recommendation's uncertainty (item 1)
    sweep_frictions_Nm: tuple[float, ...] = ()
    sweep_energies_J: tuple[float, ...] = ()  # NaN: no converged solution at that friction
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def energy_at(self, friction_Nm: float) -> float | None:
        """Energy [J] at a friction by interpolation along the curve (None off the curve)."""
        if self.optimal_Nm is None or self.energy_J is None:
            return None
        return energy_at(
            self.sweep_frictions_Nm + (self.optimal_Nm,),
            self.sweep_energies_J + (self.energy_J,),
            friction_Nm,
        )

    @property
    def preferred_in_band(self) -> bool | None:
        """Whether the preferred friction lies in the 1 % band (None when either is unknown)."""
        if self.preferred_Nm is None or self.band_Nm is None:
            return None
        low, high = self.band_Nm
        return low - 1e-9 <= self.preferred_Nm <= high + 1e-9


@dataclass(frozen=True)
class MinSwingFacts:
    """From min_swing.yaml and min_swing_trajectory.csv."""

    converged: bool
    min_swing_s: float | None
    friction_Nm: float | None
    measured_swing_s: float | None
    fastest_swing_s: float | None
    normal_converged: bool | None
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class SensitiveInput:
    """The input an output of recommend is most sensitive to (recommendation.yaml)."""

    input: str  # recommend's name, e.g. "own tendon_slack_length_m of psoas"
    kind: str  # "fit parameter" | "muscle (own part)" | "measured target"
    unit: str  # of the input
    derivative: float | None  # output unit per input unit
    contribution: float | None  # |derivative| × SD, in the output's unit
    check: str  # the finite-difference verdict ("agrees", …, "not checked")

    @property
    def words(self) -> str:
        """The input in plain words (:func:`input_in_words`)."""
        return input_in_words(self.input, self.kind)


@dataclass(frozen=True)
class Interval:
    """A sampled 5–95 % interval with its median and the samples it rests on."""

    low: float
    high: float
    median: float | None
    samples: int | None


@dataclass(frozen=True)
class RecommendationFacts:
    """From recommendation.yaml (the recommend step): the recommendation's uncertainty."""

    converged: bool
    optimal_Nm: float | None
    band_Nm: tuple[float, float] | None
    friction_interval: Interval | None
    share_in_band: float | None
    samples_requested: int | None
    min_swing_s: float | None
    min_swing_interval: Interval | None
    min_swing_friction_Nm: float | None
    friction_sensitive: SensitiveInput | None
    min_swing_sensitive: SensitiveInput | None
    notes: tuple[str, ...] = ()
    samples_rejected: int | None = None  # the measured swing ruled their inputs out


@dataclass(frozen=True)
class ObjectiveRow:
    """One row of objectives.yaml: the friction optimum under one muscle cost."""

    name: str
    label: str
    converged: bool
    optimal_Nm: float | None
    band_Nm: tuple[float, float] | None
    band_open: tuple[bool, bool]
    criterion: float | None
    unit: str


@dataclass(frozen=True)
class ClinicalFacts:
    """Everything page 1 shows; a part is None when its step did not produce it."""

    patient: Patient | None = None
    fit: FitFacts | None = None
    kinematics: KinematicsFacts | None = None
    friction: FrictionFacts | None = None
    min_swing: MinSwingFacts | None = None
    problems: tuple[str, ...] = ()  # files that could not be read
    recommendation: RecommendationFacts | None = None
    objectives: tuple[ObjectiveRow, ...] = ()

    @property
    def friction_interval_Nm(self) -> tuple[float, float] | None:
        """The 5–95 % interval of the optimal friction: recommendation.yaml's, else
        friction.yaml's own ``uncertainty.interval_Nm`` (None when neither has one)."""
        recommendation = self.recommendation
        if recommendation is not None and recommendation.friction_interval is not None:
            return (recommendation.friction_interval.low, recommendation.friction_interval.high)
        return self.friction.interval_Nm if self.friction is not None else None

    def findings_by_step(self) -> dict[str, list[str]]:
        """Contradictions between the results and the measurement (``tfcli.report.findings``),
        by the step whose result contradicts: optimise-friction, min-swing."""
        found: dict[str, list[str]] = {}
        friction = self.friction
        if friction is not None and friction.converged:
            found["optimise-friction"] = preferred_setting_findings(
                friction.preferred_Nm, friction.sweep_frictions_Nm, friction.sweep_energies_J
            )
        if self.min_swing is not None and self.min_swing.converged:
            measured = self.min_swing.measured_swing_s
            if measured is None and self.kinematics is not None:
                measured = self.kinematics.duration_s
            found["min-swing"] = min_swing_findings(
                self.min_swing.min_swing_s, measured, self.min_swing.fastest_swing_s
            )
        return {step: texts for step, texts in found.items() if texts}

    def findings(self) -> list[str]:
        """Every contradiction of :meth:`findings_by_step`, in one list."""
        return [text for texts in self.findings_by_step().values() for text in texts]


def _float(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _pair(value: Any) -> tuple[float, float] | None:
    if isinstance(value, (list, tuple)) and len(value) == 2:
        low, high = _float(value[0]), _float(value[1])
        if low is not None and high is not None:
            return (low, high)
    return None


def _read_yaml(path: Path) -> dict:
    with open(path, encoding="utf-8") as handle:
        document = yaml.safe_load(handle)
    if not isinstance(document, dict):
        raise ValueError("not a mapping")
    return document


def _read_columns(path: Path) -> dict[str, np.ndarray]:
    """A CSV of numbers as column → float array (cells that are not numbers → NaN)."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]

    def cell(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            return math.nan

    return {
        name: np.array([cell(row[i]) if i < len(row) else math.nan for row in body])
        for i, name in enumerate(header)
    }


def _fit_facts(document: dict) -> FitFacts:
    return FitFacts(
        converged=document.get("converged") is True,
        r2=_float(document.get("r2")),
        rmse_Nm=_float(document.get("rmse_Nm")),
        specific_tension_N_per_cm2=_float(document.get("specific_tension_N_per_cm2")),
        warnings=tuple(str(w) for w in document.get("warnings") or ()),
    )


# provenance facts page 1 leaves out (the trial's name says the file; the rest is detail)
PROVENANCE_SKIPPED = frozenset({"file", "frames", "first_frame", "units_source"})


def _provenance_value(key: str, value: Any) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    # "C3D (tfcli.io.c3d_files, the c3d package)" → "C3D": the module is for developers
    return text.split(" (", 1)[0] if key == "reader" else text


def provenance_lines(provenance: Any, limit: int = 4) -> tuple[str, ...]:
    """A short summary of kinematics.yaml's ``provenance`` (per trial: its first ``limit``
    scalar facts such as reader, rate, units, event source — not the file, frame counts or the
    units' source), whatever its exact layout; trials with the same facts share one line
    ("normal01, normal02: …"), so that page 1 keeps to one A4 page."""
    if not isinstance(provenance, Mapping):
        return ()
    groups: dict[str, list[str]] = {}  # facts → trials, in the trials' order
    for trial, facts in provenance.items():
        if isinstance(facts, Mapping):
            scalars = [
                f"{str(key).replace('_', ' ')} {_provenance_value(str(key), value)}"
                for key, value in facts.items()
                if isinstance(value, (str, int, float, bool)) and key not in PROVENANCE_SKIPPED
            ]
            text = ", ".join(scalars[:limit])
        else:
            text = str(facts)
        groups.setdefault(text, []).append(str(trial))
    return tuple(
        f"{', '.join(trials)}: {text}" if text else ", ".join(trials)
        for text, trials in groups.items()
    )


def _kinematics_facts(document: dict, table: dict[str, np.ndarray]) -> KinematicsFacts:
    duration = document.get("swing_duration_s") or {}
    measured: dict[str, np.ndarray] = {}
    if "time_s" in table:
        measured["time_s"] = table["time_s"]
        for name in MEASURED_CURVES:
            if f"{name}_mean" in table:
                measured[name] = table[f"{name}_mean"]
                measured[f"{name}_sd"] = table.get(f"{name}_sd", 0 * table[f"{name}_mean"])

    def reasons(entries) -> tuple[str, ...]:
        return tuple(
            f"{entry.get('trial')}: {entry.get('reason')}"
            if isinstance(entry, dict)
            else str(entry)
            for entry in entries or ()
        )

    return KinematicsFacts(
        duration_s=_float(duration.get("mean")),
        duration_sd_s=_float(duration.get("sd")),
        swings=int(duration.get("n") or len(document.get("swings") or ())),
        trials_used=tuple(str(t) for t in document.get("trials_used") or ()),
        trials_skipped=reasons(document.get("trials_skipped")),
        swings_skipped=reasons(document.get("swings_skipped")),
        measured=measured,
        provenance=provenance_lines(document.get("provenance")),
        notes=tuple(str(n) for n in document.get("notes") or ()),
    )


def _friction_facts(
    document: dict, sweep: dict[str, np.ndarray], trajectory: dict[str, np.ndarray]
) -> FrictionFacts:
    open_ends = document.get("band_1pct_open_ends") or {}
    uncertainty = document.get("uncertainty") or {}
    frictions, energies = (), ()
    if "friction_Nm" in sweep and "energy_J" in sweep:
        frictions = tuple(float(f) for f in sweep["friction_Nm"])
        energies = tuple(float(e) for e in sweep["energy_J"])
    tried = document.get("measured_friction_Nm") or ()
    return FrictionFacts(
        converged=document.get("converged") is True,
        optimal_Nm=_float(document.get("optimal_friction_Nm")),
        energy_J=_float(document.get("energy_J")),
        band_Nm=_pair(document.get("band_1pct_Nm")),
        band_open=(bool(open_ends.get("low")), bool(open_ends.get("high"))),
        range_Nm=_pair(document.get("friction_range_Nm")),
        max_feasible_Nm=_float(document.get("max_feasible_friction_Nm")),
        energy_increase_at_max_feasible=_float(document.get("energy_increase_at_max_feasible")),
        tried_Nm=tuple(f for f in (_float(v) for v in tried) if f is not None),
        preferred_Nm=_float(document.get("preferred_friction_Nm")),
        interval_Nm=_pair(
            uncertainty.get("interval_Nm") if isinstance(uncertainty, dict) else None
        ),
        sweep_frictions_Nm=frictions,
        sweep_energies_J=energies,
        trajectory=trajectory,
        notes=tuple(str(n) for n in document.get("notes") or ()),
    )


def _min_swing_facts(document: dict, trajectory: dict[str, np.ndarray]) -> MinSwingFacts:
    normal = document.get("normal_swing_converged")
    return MinSwingFacts(
        converged=document.get("converged") is True,
        min_swing_s=_float(document.get("min_swing_s")),
        friction_Nm=_float(document.get("friction_Nm")),
        measured_swing_s=_float(document.get("measured_swing_s")),
        fastest_swing_s=_float(document.get("fastest_swing_s")),
        normal_converged=normal if isinstance(normal, bool) else None,
        trajectory=trajectory,
        notes=tuple(str(n) for n in document.get("notes") or ()),
    )


def _int(value: Any) -> int | None:
    return int(value) if isinstance(value, int) and not isinstance(value, bool) else None


def _interval(value: Any) -> Interval | None:
    if not isinstance(value, Mapping):
        return None
    low, high = _float(value.get("low")), _float(value.get("high"))
    if low is None or high is None:
        return None
    return Interval(low, high, _float(value.get("median")), _int(value.get("converged_samples")))


def _sensitive(value: Any) -> SensitiveInput | None:
    if not isinstance(value, Mapping) or not value.get("input"):
        return None
    check = value.get("finite_difference_check")
    verdict = check.get("verdict") if isinstance(check, Mapping) else None
    return SensitiveInput(
        input=str(value.get("input")),
        kind=str(value.get("kind") or ""),
        unit=str(value.get("unit") or ""),
        derivative=_float(value.get("derivative")),
        contribution=_float(value.get("contribution")),
        check=str(verdict or "not checked"),
    )


def _recommendation_facts(document: dict) -> RecommendationFacts:
    recommendation = document.get("recommendation") or {}
    samples = document.get("samples") or {}
    sensitivities = document.get("sensitivities") or {}

    def top(output: str) -> SensitiveInput | None:
        entry = sensitivities.get(output) if isinstance(sensitivities, Mapping) else None
        return _sensitive(entry.get("most_sensitive_input")) if isinstance(entry, Mapping) else None

    if not isinstance(recommendation, Mapping):
        recommendation = {}
    return RecommendationFacts(
        converged=document.get("converged") is True,
        optimal_Nm=_float(recommendation.get("optimal_friction_Nm")),
        band_Nm=_pair(recommendation.get("band_1pct_Nm")),
        friction_interval=_interval(recommendation.get("optimal_friction_interval_Nm")),
        share_in_band=_float(recommendation.get("share_of_samples_in_band")),
        samples_requested=_int(samples.get("requested")) if isinstance(samples, Mapping) else None,
        min_swing_s=_float(recommendation.get("min_swing_s")),
        min_swing_interval=_interval(recommendation.get("min_swing_interval_s")),
        min_swing_friction_Nm=_float(recommendation.get("min_swing_friction_Nm")),
        friction_sensitive=top("optimal_friction"),
        min_swing_sensitive=top("min_swing"),
        notes=tuple(str(n) for n in document.get("notes") or ()),
        samples_rejected=_int(samples.get("infeasible")) if isinstance(samples, Mapping) else None,
    )


def _objective_rows(document: dict) -> tuple[ObjectiveRow, ...]:
    rows = []
    for entry in document.get("objectives") or ():
        if not isinstance(entry, Mapping):
            continue
        low, high = _float(entry.get("band_1pct_low_Nm")), _float(entry.get("band_1pct_high_Nm"))
        rows.append(
            ObjectiveRow(
                name=str(entry.get("objective") or ""),
                label=str(entry.get("label") or entry.get("objective") or ""),
                converged=entry.get("converged") is True,
                optimal_Nm=_float(entry.get("optimal_friction_Nm")),
                band_Nm=(low, high) if low is not None and high is not None else None,
                band_open=(entry.get("band_open_low") is True, entry.get("band_open_high") is True),
                criterion=_float(entry.get("criterion")),
                unit=str(entry.get("unit") or ""),
            )
        )
    return tuple(rows)


def read_clinical_facts(
    folder: Path | str, trusted: Collection[str] | None = None, patient: Patient | None = None
) -> ClinicalFacts:
    """The facts of page 1 from the files in ``folder`` (a subject's output folder).

    ``trusted``: the file names (relative to ``folder``) that steps of this run reported as
    their outputs; others are ignored (None: every file present is read). A file that cannot
    be read is named in ``problems``, never fatal.
    """
    folder = Path(folder)
    problems: list[str] = []

    def usable(name: str) -> Path | None:
        path = folder / name
        if trusted is not None and name not in trusted:
            return None
        return path if path.is_file() else None

    def load(name: str, reader):
        path = usable(name)
        if path is None:
            return None
        try:
            return reader(path)
        except (OSError, ValueError, yaml.YAMLError, csv.Error) as error:
            problems.append(f"could not read {name}: {error}")
            return None

    fit_document = load("muscles.yaml", _read_yaml)
    kinematics_document = load("kinematics.yaml", _read_yaml)
    friction_document = load("friction.yaml", _read_yaml)
    min_swing_document = load("min_swing.yaml", _read_yaml)
    kinematics = None
    if kinematics_document is not None:
        table = load("kinematics.csv", _read_columns) or {}
        kinematics = _kinematics_facts(kinematics_document, table)
    friction = None
    if friction_document is not None:
        friction = _friction_facts(
            friction_document,
            load("friction_sweep.csv", _read_columns) or {},
            load("friction_trajectory.csv", _read_columns) or {},
        )
    min_swing = None
    if min_swing_document is not None:
        min_swing = _min_swing_facts(
            min_swing_document, load("min_swing_trajectory.csv", _read_columns) or {}
        )
    recommendation_document = load("recommendation.yaml", _read_yaml)
    objectives_document = load("objectives.yaml", _read_yaml)
    return ClinicalFacts(
        patient=patient,
        fit=_fit_facts(fit_document) if fit_document is not None else None,
        kinematics=kinematics,
        friction=friction,
        min_swing=min_swing,
        problems=tuple(problems),
        recommendation=(
            _recommendation_facts(recommendation_document)
            if recommendation_document is not None
            else None
        ),
        objectives=_objective_rows(objectives_document) if objectives_document else (),
    )


# ----------------------------------------------------------------------------- words
def _relative_text(energy: float | None, optimum: float | None) -> str:
    if energy is None or optimum is None or optimum <= 0:
        return ""
    return f"{100.0 * (energy / optimum - 1.0):+.1f} %"


def recommendation_sentences(friction: FrictionFacts) -> tuple[str, list[str]]:
    """(headline, further sentences) of the friction recommendation, in plain words."""
    if not friction.converged or friction.optimal_Nm is None:
        return (
            "No friction recommendation: the optimisation did not converge.",
            ["A result that did not converge is not a result; see the technical details."],
        )
    headline = f"Recommended knee friction: {friction.optimal_Nm:.2f} N·m"
    sentences = []
    if friction.band_Nm is not None:
        low, high = friction.band_Nm
        sentences.append(
            f"Any setting from {low:.2f} to {high:.2f} N·m costs at most 1 % more muscle energy"
            f" per swing than the optimum ({number(friction.energy_J, 2, 'J')} per swing)."
        )
        ends = [name for name, is_open in zip(("lower", "upper"), friction.band_open) if is_open]
        if ends:
            sentences.append(
                f"The band reaches the {' and '.join(ends)} end of the frictions explored"
                " (or a friction without a solution): it may extend further."
            )
    preferred = friction.preferred_Nm
    if preferred is not None:
        energy = friction.energy_at(preferred)
        relative = _relative_text(energy, friction.energy_J)
        if friction.preferred_in_band:
            sentences.append(
                f"The preferred setting {preferred:.2f} N·m lies inside the 1 % band"
                f" (energy {relative} vs the optimum): keeping it costs practically nothing."
            )
        elif energy is None and friction.band_Nm is not None:
            sentences.append(
                f"The preferred setting {preferred:.2f} N·m lies outside the 1 % band, where the"
                " model finds no swing that reaches the measured heel strike although the"
                " subject walks with it (see the warnings); the model's optimum is"
                f" {friction.optimal_Nm:.2f} N·m."
            )
        elif friction.band_Nm is not None:
            cost = f" (energy {relative} vs the optimum)" if relative else ""
            direction = "lower" if preferred > friction.optimal_Nm else "higher"
            sentences.append(
                f"The preferred setting {preferred:.2f} N·m lies outside the 1 % band{cost}:"
                f" the model suggests trying a {direction} friction, towards"
                f" {friction.optimal_Nm:.2f} N·m."
            )
    tried = [f for f in friction.tried_Nm if preferred is None or abs(f - preferred) > 1e-9]
    if tried:
        placed = []
        for value in tried:
            relative = _relative_text(friction.energy_at(value), friction.energy_J)
            placed.append(f"{value:.2f} N·m ({relative or 'no solution'})")
        sentences.append("Other settings tried: " + ", ".join(placed) + ".")
    if friction.max_feasible_Nm is not None:
        increase = friction.energy_increase_at_max_feasible
        more = f", where the energy is {100 * increase:+.0f} %" if increase is not None else ""
        sentences.append(
            f"Above {friction.max_feasible_Nm:.2f} N·m the model finds no swing that reaches the"
            f" measured heel-strike state{more}."
        )
    return headline, sentences


# recommend's Hill-parameter names (tfcli.study.uncertainty) → words
_HILL_WORDS = {
    "max_isometric_force_N": "maximal force",
    "optimal_fiber_length_m": "optimal fibre length",
    "tendon_slack_length_m": "tendon slack length",
}
_FIT_WORDS = {
    "specific_tension_N_per_cm2": "the muscles' specific tension (fitted)",
    "optimal_fiber_length_scale": "the fitted scale of the muscles' optimal fibre lengths",
    "tendon_slack_length_scale": "the fitted scale of the muscles' tendon slack lengths",
}


def _muscle_possessive(name: str) -> str:
    words = name.replace("_", " ").strip()
    return f"{words}'" if words.endswith("s") else f"{words}'s"


def input_in_words(name: str, kind: str = "") -> str:
    """An input of recommend in plain words: "own max_isometric_force_N of psoas" → "the
    psoas' maximal force", "fit: optimal_fiber_length_m[hamstrings]" → "the hamstrings'
    optimal fibre length (fitted)", a measured target → "the measured …"."""
    text = name.strip()
    if text.startswith("own ") and " of " in text:
        key, muscle = text[4:].split(" of ", 1)
        return f"the {_muscle_possessive(muscle)} {_HILL_WORDS.get(key, key.replace('_', ' '))}"
    if text.startswith("fit: "):
        parameter = text[5:]
        if parameter in _FIT_WORDS:
            return _FIT_WORDS[parameter]
        if "[" in parameter and parameter.endswith("]"):
            key, muscle = parameter[:-1].split("[", 1)
            words = _HILL_WORDS.get(key, key.replace("_", " "))
            return f"the {_muscle_possessive(muscle)} {words} (fitted)"
        return f"the fitted {parameter.replace('_', ' ')}"
    if kind == "measured target" or not kind:
        return f"the measured {text}"
    return text


def sensitivity_sentence(top: SensitiveInput | None, unit: str, digits: int) -> str:
    """ "most sensitive to the psoas' maximal force: ±0.12 N·m per SD" (empty without one)."""
    if top is None or top.contribution is None:
        return ""
    return f"most sensitive to {top.words}: ±{top.contribution:.{digits}f} {unit} per SD"


def uncertainty_sentences(
    recommendation: RecommendationFacts | None, status: str | None = None
) -> tuple[list[str], bool]:
    """(sentences, computed) on the recommendation's sampled interval, the share of samples in
    the 1 % band and the most sensitive input; ``computed`` False when there is no interval
    (the sentences then say why)."""
    if recommendation is None:
        if status == "failed":
            return [
                "Uncertainty interval of the recommendation: not computed (the recommend step"
                " failed; see the technical details)."
            ], False
        if status == "skipped":
            return [
                "Uncertainty interval of the recommendation: not computed (the recommend step"
                " was not run: a step it needs failed)."
            ], False
        return [UNCERTAINTY_PENDING], False
    interval = recommendation.friction_interval
    if interval is None:
        return [
            "Uncertainty interval of the recommendation: not computed (fewer than two of the"
            f" {recommendation.samples_requested or 0} samples converged)."
        ], False
    samples = f"{interval.samples} " if interval.samples is not None else ""
    median = f", median {interval.median:.2f} N·m" if interval.median is not None else ""
    sentence = (
        f"Uncertainty: the optimum of {samples}samples of the fitted muscles and the measured"
        f" swings lies between {interval.low:.2f} and {interval.high:.2f} N·m (5–95 %{median})"
    )
    if recommendation.share_in_band is not None:
        sentence += f"; {100 * recommendation.share_in_band:.0f} % of them lie in the 1 % band"
    sentences = [sentence + "."]
    if recommendation.samples_rejected:
        sentences.append(
            f"{recommendation.samples_rejected} of the {recommendation.samples_requested or 0}"
            " samples were ruled out: with their muscle values the model cannot make the"
            " swing this person was measured making."
        )
    sensitive = sensitivity_sentence(recommendation.friction_sensitive, "N·m", 2)
    if sensitive:
        sentences.append(sensitive[0].upper() + sensitive[1:] + ".")
    return sentences, True


def min_swing_uncertainty(recommendation: RecommendationFacts | None) -> str:
    """The minimum swing's sampled interval and most sensitive input, one sentence ("")."""
    if recommendation is None or recommendation.min_swing_interval is None:
        return ""
    interval = recommendation.min_swing_interval
    text = f"Sampled 5–95 %: {interval.low:.3f}–{interval.high:.3f} s"
    sensitive = sensitivity_sentence(recommendation.min_swing_sensitive, "s", 3)
    return text + (f"; {sensitive}." if sensitive else ".")


def min_swing_sentence(min_swing: MinSwingFacts, kinematics: KinematicsFacts | None) -> str:
    """The shortest swing against the measured ones, in one sentence."""
    if not min_swing.converged or min_swing.min_swing_s is None:
        return "Shortest swing: not computed (the optimisation did not converge)."
    measured = min_swing.measured_swing_s
    sd = kinematics.duration_sd_s if kinematics is not None else None
    parts = [f"normal {number(measured, 3, 's')}" + (f" ± {sd:.3f} s" if sd else "")]
    if min_swing.fastest_swing_s is not None:
        parts.append(f"fastest {number(min_swing.fastest_swing_s, 3, 's')}")
    return (
        f"Shortest swing the model finds at {number(min_swing.friction_Nm, 2, 'N·m')}:"
        f" {min_swing.min_swing_s:.3f} s (measured: {', '.join(parts)})."
    )


def caveats(facts: ClinicalFacts) -> list[str]:
    """What the recommendation rests on, for the reader to weigh."""
    items = []
    if facts.fit is not None:
        items.append(
            f"The residual-limb muscles come from a fit to the dynamometer curves"
            f" (R² {number(facts.fit.r2, 3)})."
        )
    else:
        items.append(
            "No fitted muscles: the model uses reference muscle values, not this subject's."
        )
    if facts.kinematics is not None:
        items.append(
            f"The swing's duration, toe-off and heel-strike states are the mean of"
            f" {facts.kinematics.swings} measured swings"
            f" ({number(facts.kinematics.duration_s, 3, 's')}); a faster or slower walk gives"
            " a different optimum."
        )
    items.append(
        "Energy is the modelled metabolic energy of the residual-limb muscles over one swing"
        " (Bhargava et al. 2004), not the whole body's; stance is not modelled."
    )
    return items


# ----------------------------------------------------------------------------- page
def _patient_boxes(patient: Patient | None) -> list[str]:
    if patient is None:
        return [
            "<div class='box'><h3>Patient</h3>"
            "<p class='neutral'>subject.yaml could not be read.</p></div>"
        ]
    who = [
        ("subject", escape(patient.id)),
        ("sex, age", escape(f"{patient.sex or '—'}, {number(patient.age_years, 0, 'years')}")),
        (
            "height, mass",
            escape(f"{number(patient.height_m, 2, 'm')}, {number(patient.mass_kg, 1, 'kg')}"),
        ),
    ]
    if patient.amputee:
        who.append(
            (
                "residual limb",
                escape(
                    f"transfemoral, {patient.side} side,"
                    f" {number(patient.residual_length_m, 2, 'm')}"
                ),
            )
        )
        device = [
            ("knee device", escape(patient.device or "—")),
            ("friction setting", escape(number(patient.friction_setting_Nm, 2, "N·m"))),
            ("preferred setting", escape(number(patient.preferred_friction_Nm, 2, "N·m"))),
            (
                "settings tried",
                escape(", ".join(f"{f:.2f}" for f in patient.tried_frictions_Nm) + " N·m")
                if patient.tried_frictions_Nm
                else "—",
            ),
            ("shank + foot mass", escape(number(patient.shank_foot_mass_kg, 2, "kg"))),
        ]
        device_html = f"<div class='box'><h3>Prosthesis</h3>{facts_table(device)}</div>"
    else:
        who.append(("limb", escape(f"intact, {patient.side} side")))
        device_html = (
            "<div class='box'><h3>Prosthesis</h3><p class='neutral'>none (intact limb): the"
            " knee friction and the shortest swing do not apply</p></div>"
        )
    return [f"<div class='box'><h3>Patient</h3>{facts_table(who)}</div>", device_html]


def _recommendation_panel(facts: ClinicalFacts, statuses: Mapping[str, str]) -> str:
    parts = []
    friction = facts.friction
    if friction is not None:
        headline, sentences = recommendation_sentences(friction)
        parts.append(f"<p class='headline'>{escape(headline)}</p>")
        parts += [f"<p>{escape(sentence)}</p>" for sentence in sentences]
        if facts.recommendation is None and friction.interval_Nm is not None:
            low, high = friction.interval_Nm  # friction.yaml's own interval
            parts.append(
                f"<p>Uncertainty interval of the recommendation: {low:.2f}–{high:.2f} N·m.</p>"
            )
        elif friction.converged:
            sentences, computed = uncertainty_sentences(
                facts.recommendation, statuses.get("recommend")
            )
            css = "" if computed else " class='placeholder'"
            parts.append(f"<p{css}>{escape(' '.join(sentences))}</p>")
    else:
        status = statuses.get("optimise-friction")
        reason = {
            "not_applicable": "not applicable (no prosthetic knee)",
            "failed": "the optimisation failed (see the technical details)",
            "skipped": "not run: a step it needs failed",
            None: "not run in this batch",
        }.get(status, "no result")
        parts.append(f"<p class='headline'>Knee friction: {escape(reason)}</p>")
    if facts.min_swing is not None:
        contradiction = (
            " <span class='warn'>Longer than a swing the subject walked: the model cannot"
            " reproduce this subject's swing, so this is not the subject's limit (see the"
            " warnings).</span>"
            if facts.findings_by_step().get("min-swing")
            else ""
        )
        sentence = escape(min_swing_sentence(facts.min_swing, facts.kinematics))
        if facts.min_swing.converged:
            spread = min_swing_uncertainty(facts.recommendation)
            sentence += f" {escape(spread)}" if spread else ""
        parts.append(f"<p>{sentence}{contradiction}</p>")
    elif statuses.get("min-swing") not in (None, "not_applicable"):
        parts.append(
            f"<p>Shortest swing: {escape(statuses.get('min-swing', '').replace('_', ' '))}.</p>"
        )
    if friction is not None and friction.converged:
        parts.append(
            "<p><b>Caveats.</b></p><ul>"
            + "".join(f"<li>{escape(item)}</li>" for item in caveats(facts))
            + "</ul>"
        )
    return f"<div class='box recommendation'>{''.join(parts)}</div>"


def _r2_verdict(r2: float | None) -> str:
    if r2 is None:
        return "<span class='neutral'>—</span>"
    if r2 >= 0.95:
        css, word = "good", "good"
    elif r2 >= FIT_R2_WARNING:
        css, word = "warn", "fair"
    else:
        css, word = "bad", "poor"
    return f"<span class='{css}'>{r2:.3f} ({word})</span>"


def quality_box(facts: ClinicalFacts) -> str:
    """The data-quality facts: muscle fit, measured swings, what was left out, provenance."""
    rows = []
    if facts.fit is not None:
        fit = facts.fit
        rows.append(
            (
                "muscle fit",
                f"R² {_r2_verdict(fit.r2)}, RMS error {escape(number(fit.rmse_Nm, 2, 'N·m'))},"
                f" specific tension {escape(number(fit.specific_tension_N_per_cm2, 1, 'N/cm²'))}",
            )
        )
    elif facts.patient is not None and not facts.patient.amputee:
        rows.append(("muscle fit", "none: reference muscle values of an intact limb"))
    else:
        rows.append(("muscle fit", "<span class='warn'>none (reference muscle values)</span>"))
    if facts.kinematics is not None:
        kin = facts.kinematics
        duration = number(kin.duration_s, 3, "s")
        if kin.duration_sd_s is not None:
            duration += f" ± {kin.duration_sd_s:.3f} s"
        rows.append(
            (
                "measured swings",
                escape(f"{kin.swings} from {len(kin.trials_used)} trial(s), duration {duration}"),
            )
        )
        skipped = kin.trials_skipped + kin.swings_skipped
        if skipped:
            rows.append(("left out", "<br>".join(escape(s) for s in skipped)))
        if kin.provenance:
            rows.append(("provenance", "<br>".join(escape(line) for line in kin.provenance)))
    return f"<div class='box'><h3>Data quality</h3>{facts_table(rows)}</div>"


def warnings_box(warnings: Sequence[str], shown: int = 6) -> str:
    """The warnings (the first ``shown``; all are on the technical page)."""
    if warnings:
        items = "".join(f"<li>{escape(w)}</li>" for w in warnings[:shown])
        more = len(warnings) - shown
        tail = f"<p class='meta'>… and {more} more on the technical page.</p>" if more > 0 else ""
        listing = (
            f"<p class='warn'>{len(warnings)} warning(s) — read them before acting on the"
            f" results:</p><ul>{items}</ul>{tail}"
        )
    else:
        listing = "<p class='good'>No warnings.</p>"
    return f"<div class='box warnings'>{listing}</div>"


def _figure(uri: str, caption: str, wide: bool = False) -> str:
    css = " class='wide'" if wide else ""
    return (
        f'<figure{css}><img src="{uri}" alt="{escape(caption)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def clinical_figures(facts: ClinicalFacts) -> list[str]:
    """The page's figures as ``<figure>`` elements with embedded PNGs."""
    figures = []
    friction = facts.friction
    measured = facts.kinematics.measured if facts.kinematics is not None else {}
    if friction is not None and friction.converged and friction.optimal_Nm is not None:
        figure = energy_curve_figure(
            friction.sweep_frictions_Nm,
            friction.sweep_energies_J,
            (friction.optimal_Nm, friction.energy_J),
            friction.band_Nm,
            friction.max_feasible_Nm,
            friction.tried_Nm,
            friction.preferred_Nm,
            facts.friction_interval_Nm,
            size_in=(3.6, 2.9),
            legend_columns=1,
        )
        figures.append(
            _figure(
                figure_data_uri(figure),
                "Energy against friction: green, within 1 % of the least; blue, settings tried"
                " and preferred.",
            )
        )
    minimum = facts.min_swing
    if minimum is not None and minimum.converged and "time_s" in minimum.trajectory:
        kin = facts.kinematics
        figure = min_swing_figure(
            minimum.trajectory["time_s"],
            minimum.trajectory["knee_flexion_rad"],
            measured,
            minimum.measured_swing_s or (kin.duration_s if kin else math.nan),
            kin.duration_sd_s if kin else None,
            minimum.fastest_swing_s,
            size_in=(3.6, 3.9),
            stacked=True,
        )
        figures.append(
            _figure(
                figure_data_uri(figure),
                "Shortest swing (model) against the measured swings.",
            )
        )
    if friction is not None and friction.converged and "time_s" in friction.trajectory:
        figure = swing_comparison_figure(
            friction.trajectory["time_s"],
            friction.trajectory["hip_flexion_rad"],
            friction.trajectory["knee_flexion_rad"],
            measured,
            f"Swing at {friction.optimal_Nm:.2f} N·m vs measured",
            size_in=(3.6, 3.9),
            stacked=True,
        )
        figures.append(
            _figure(
                figure_data_uri(figure),
                "The swing at the recommended friction against the measured one.",
            )
        )
    elif friction is None and measured and "time_s" in measured:
        figure = swing_comparison_figure(
            None,
            None,
            None,
            measured,
            "Measured swing (mean ± 1 SD)",
            size_in=(3.6, 3.9),
            stacked=True,
        )
        figures.append(
            _figure(figure_data_uri(figure), "Hip and knee flexion of the measured swings.")
        )
    return figures


def objectives_section(facts: ClinicalFacts) -> str:
    """Page 2's small table "the optimum under other muscle costs" (objectives.yaml); "" when
    the objectives step did not run."""
    if not facts.objectives:
        return ""
    rows = []
    for row in facts.objectives:
        if not row.converged or row.optimal_Nm is None:
            rows.append(
                f"<tr><td>{escape(row.label)}</td><td colspan='3' class='bad'>no converged"
                " optimum</td></tr>"
            )
            continue
        if row.band_Nm is not None:
            band = f"{row.band_Nm[0]:.2f}–{row.band_Nm[1]:.2f} N·m"
            if any(row.band_open):
                band += " (open)"
        else:
            band = "—"
        criterion = f"{row.criterion:.4g} {row.unit}" if row.criterion is not None else "—"
        rows.append(
            f"<tr><td>{escape(row.label)}</td><td class='number'>"
            f"{escape(number(row.optimal_Nm, 2, 'N·m'))}</td><td class='nowrap'>{escape(band)}"
            f"</td><td class='number'>{escape(criterion)}</td></tr>"
        )
    return (
        "<h2>The optimum under other muscle costs</h2>"
        "<p class='meta'>The knee friction each cost would recommend (same model and swing);"
        " which cost a person minimises during swing is an open question.</p>"
        + table(("muscle cost", "optimal friction", "1 % band", "criterion"), rows)
    )


def render_clinical_page(
    facts: ClinicalFacts,
    warnings: Sequence[str],
    statuses: Mapping[str, str],
    generated_at: str,
    version: str,
) -> str:
    """Page 1 of report.html (an HTML fragment)."""
    subject = facts.patient.id if facts.patient is not None else "subject"
    amputee = facts.patient.amputee if facts.patient is not None else facts.friction is not None
    title = f"Prosthetic knee setting — {subject}" if amputee else f"Swing analysis — {subject}"
    figures = clinical_figures(facts)
    figure_html = (
        f"<div class='figures'>{''.join(figures)}</div>"
        if figures
        else "<p class='neutral'>No figures: no swing result was computed.</p>"
    )
    problems = "".join(f"<p class='bad'>{escape(p)}</p>" for p in facts.problems)
    return (
        f"<section class='clinical'><h1>{escape(title)}</h1>"
        f"<p class='meta'>tfswing {escape(version)} · generated {escape(generated_at)} · results"
        " of a musculoskeletal model of this subject; page 2: technical detail</p>"
        f"<div class='columns'>{''.join(_patient_boxes(facts.patient) + [quality_box(facts)])}"
        "</div>"
        f"{_recommendation_panel(facts, statuses)}"
        f"{warnings_box(warnings)}{problems}"
        f"{figure_html}</section>"
    )
