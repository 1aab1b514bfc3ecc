"""``tfswing recommend`` and ``tfswing objectives`` on a copy of TF01 (issue 15 items 1–2).

The inputs of a fitted case reproduce the fit's reported SDs and the trials' SDs; the commands
write their reports with the one header; bad options exit 2 before anything is loaded. The
numerical proofs (sensitivities against re-solves, coverage, the objectives' order) are in
``test_sensitivity.py`` on the development model.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import run_main

from tfcli.report.fit import write_fit_report
from tfcli.study.case import FITTED, load_case

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def tf01(tmp_path_factory):
    """TF01 copied, fitted once into its output folder (the cache the commands reuse)."""
    root = tmp_path_factory.mktemp("recommend")
    folder = root / "subjects" / "TF01"
    shutil.copytree(REPO / "subjects" / "TF01", folder)
    out = root / "reports"
    case = load_case(folder, out, write_fit=write_fit_report)
    assert case.parameters.fitted_now
    return folder, out, case


def test_the_inputs_of_a_fitted_case_reproduce_the_fits_and_the_trials_sds(tf01):
    from tfcli.study.swing import prepare_swing
    from tfcli.study.uncertainty import uncertain_inputs

    _, out, case = tf01
    prepared = prepare_swing(case)
    inputs = uncertain_inputs(case, prepared)
    document = yaml.safe_load((out / "TF01" / "muscles.yaml").read_text(encoding="utf-8"))
    directions = inputs.directions
    k, e, t = inputs.counts
    assert k == len(document["uncertainty"]["parameter_names"]) and t == 10
    # every fitted muscle's SD as the fit reports it: the shared parameters' part (their
    # correlations kept) plus the muscle's own part where that adds ≥ 10 % of the variance
    for muscle, values in document["muscles"].items():
        assert case.parameters.sources[muscle] == FITTED
        for key, reported in values["uncertainty"].items():
            row = np.array(
                [
                    next((c for m, f, c in d.muscles if m == muscle and f == key), 0.0)
                    for d in directions
                ]
            )
            implied = math.sqrt(row @ inputs.covariance @ row)
            assert math.sqrt(0.9) * reported <= implied * (1 + 1e-9), (muscle, key)
            assert implied <= reported * (1 + 1e-6), (muscle, key)
    # σ moves every F0 by the muscle's PCSA (F0 = σ·PCSA)
    sigma = next(d for d in directions if d.name == "fit: specific_tension_N_per_cm2")
    for muscle, _, coefficient in sigma.muscles:
        assert coefficient == pytest.approx(document["muscles"][muscle]["pcsa_cm2"], rel=1e-6)
    # the targets' SDs are the trials' (ddof 1)
    kinematics = prepared.kinematics
    by_name = {d.name: d for d in directions}
    assert by_name["swing duration"].sd == pytest.approx(kinematics.duration_s.sd, rel=1e-9)
    assert by_name["knee flexion at toe-off"].sd == pytest.approx(
        kinematics.initial["knee_flexion_rad"].sd, rel=1e-9
    )
    assert by_name["thigh angular velocity at heel strike"].sd == pytest.approx(
        kinematics.terminal["thigh_velocity_rad_s"].sd, rel=1e-9
    )
    # seeded: the same draws twice
    first = inputs.sample(5, np.random.default_rng(3))
    assert np.array_equal(first, inputs.sample(5, np.random.default_rng(3)))
    assert np.all(np.isfinite(first))


@pytest.mark.slow
def test_recommend_writes_the_recommendation_with_its_interval_and_header(runner, tf01):
    folder, out, _ = tf01
    result = run_main(
        runner, "recommend", folder, "--out", out, "--samples", "3", "--mesh", "8", "--quiet"
    )
    assert result.exit_code == 0, result.output
    assert "recommended knee friction" in result.output and "most sensitive" in result.output
    report = out / "TF01"
    document = yaml.safe_load((report / "recommendation.yaml").read_text(encoding="utf-8"))
    assert document["command"] == "recommend" and document["subject"] == "TF01"
    assert "fitted_muscles" in document["inputs_sha256"]
    assert document["muscle_parameters"]["sources"]["psoas"] == "fitted"
    recommendation = document["recommendation"]
    low, high = recommendation["band_1pct_Nm"]
    assert low < recommendation["optimal_friction_Nm"] < high
    samples = document["samples"]
    assert (
        samples["requested"] == 3
        and samples["converged"]
        + samples["not_converged"]
        + (samples["partly_converged"] + samples["invalid_inputs"])
        == 3
    )
    if samples["converged"] >= 2:
        interval = recommendation["optimal_friction_interval_Nm"]
        assert interval["low"] <= interval["median"] <= interval["high"]
        assert 0.0 <= recommendation["share_of_samples_in_band"] <= 1.0
    names = [entry["name"] for entry in document["inputs"]["list"]]
    top = document["sensitivities"]["optimal_friction"]["most_sensitive_input"]
    assert top["input"] in names and recommendation["most_sensitive_input"]["optimal_friction"]
    assert top["finite_difference_check"]["verdict"] in (
        "agrees",
        "agrees on one side",
        "differs",
        "not computed",
    )
    assert document["timing"]["cpu_s"] > 0
    table = (report / "recommendation_samples.csv").read_text(encoding="utf-8").splitlines()
    assert len(table) == 4 and table[0].startswith("sample,status,optimal_friction_Nm")
    assert (report / "recommendation.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "option, value, key",
    [("--samples", "-1", "--samples"), ("--starts", "0", "--starts"), ("--mesh", "2", "mesh")],
)
def test_recommend_refuses_bad_options_before_loading(runner, tmp_path, option, value, key):
    out = tmp_path / "reports"
    result = run_main(runner, "recommend", REPO / "subjects" / "TF01", "--out", out, option, value)
    assert result.exit_code == 2, result.output
    assert key in result.output and "Traceback" not in result.output
    assert not (out / "TF01" / "recommendation.yaml").exists()


def test_objectives_refuses_a_sweep_too_short_for_a_band(runner, tmp_path):
    result = run_main(
        runner, "objectives", REPO / "subjects" / "TF01", "--out", tmp_path, "--sweep", "0"
    )
    assert result.exit_code == 2 and "--sweep" in result.output, result.output
    unknown = run_main(
        runner, "objectives", REPO / "subjects" / "TF01", "--out", tmp_path, "--objective", "x"
    )
    assert unknown.exit_code == 2 and "--objective" in unknown.output


@pytest.mark.slow
def test_objectives_writes_one_table_and_one_plot(runner, tf01):
    folder, out, _ = tf01
    result = run_main(
        runner,
        "objectives",
        folder,
        "--out",
        out,
        "--objective",
        "metabolic",
        "--objective",
        "fatigue",
        "--sweep",
        "4",
        "--starts",
        "1",
        "--mesh",
        "8",
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    report = out / "TF01"
    document = yaml.safe_load((report / "objectives.yaml").read_text(encoding="utf-8"))
    assert document["command"] == "objectives"
    rows = {row["objective"]: row for row in document["objectives"]}
    assert set(rows) == {"metabolic", "fatigue"}
    for row in rows.values():
        assert row["converged"]
        assert row["band_1pct_low_Nm"] <= row["optimal_friction_Nm"] <= row["band_1pct_high_Nm"]
        assert len(row["curve"]) == 4
    table = (report / "objectives.csv").read_text(encoding="utf-8").splitlines()
    assert len(table) == 3 and "optimal_friction_Nm" in table[0]
    assert (report / "objectives.png").stat().st_size > 10_000


def _pid_after_a_pause(item):
    import os
    import time

    time.sleep(0.05)
    return os.getpid()


def test_the_samples_are_shared_with_a_forked_worker():
    """Both processes take items (a child that fails at start would leave all to this one)."""
    import os

    from tfcli.ocp.sensitivity import SharedWork

    pids = SharedWork(_pid_after_a_pause, range(8), workers=2).finish()
    assert len(pids) == 8 and os.getpid() in pids and len(set(pids)) == 2


def test_the_samples_are_truncated_to_the_bounds_not_clipped_onto_them():
    """A Gaussian input N(0, 1) with its lower bound at −0.62 SD (TF02's rectus femoris fibre
    length): clipping put 27 % of the samples on the bound. Truncated (redrawn), none lies on
    it, and the mean is the truncated normal's, φ(α)/(1 − Φ(α)) = 0.514 for α = −0.62
    (4000 seeded draws: standard error 0.013; tolerance 0.04)."""
    from tfcli.ocp.sensitivity import InputDirection
    from tfcli.study.uncertainty import UncertainInputs

    alpha = -0.62
    inputs = UncertainInputs(
        directions=[InputDirection("fit: x", "-", 1.0, kind="fit parameter")],
        covariance=np.eye(1),
        fit_factor=np.eye(1),
        own_sd=np.zeros(0),
        target_factor=np.zeros((0, 0)),
        amount_bounds=[(alpha, math.inf)],
        sources={},
    )
    draws = inputs.sample(4000, np.random.default_rng(11))[:, 0]
    assert draws.min() > alpha
    assert np.mean(draws <= alpha + 1e-12) == 0.0
    density = math.exp(-0.5 * alpha**2) / math.sqrt(2 * math.pi)
    expected = density / (1 - 0.5 * (1 + math.erf(alpha / math.sqrt(2))))
    assert abs(draws.mean() - expected) < 0.04
