"""Report of ``recommend``: recommendation.yaml, recommendation_samples.csv, recommendation.png.

``recommendation.yaml`` — the one report header (``case_header``), then the recommendation in
plain numbers (the optimal friction with its 5–95 % interval and median, the nominal 1 % band,
the share of samples whose optimum lies in it, the minimum swing with its interval, the most
sensitive input of each with its finite-difference check), how the samples were drawn, every
input with its SD, every input's NLP sensitivity, the nominal solves and the CPU time.
``recommendation_samples.csv`` — one row per sample: its input deviations and both optima.
``recommendation.png`` — the sampled optima against the nominal one, band and interval, and the
inputs' contributions (|∂/∂input| × SD) to each output's spread.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from tfcli.io.writers import write_csv, write_figure, write_yaml
from tfcli.report.header import case_header

YAML_FILE = "recommendation.yaml"
SAMPLES_FILE = "recommendation_samples.csv"
FIGURE_FILE = "recommendation.png"
OUTPUTS = (YAML_FILE, SAMPLES_FILE, FIGURE_FILE)
CONTRIBUTIONS_SHOWN = 8


def _number(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _interval(interval) -> dict[str, Any] | None:
    if interval is None:
        return None
    return {
        "low": interval.low,
        "median": interval.median,
        "high": interval.high,
        "percentiles": [100 * p for p in interval.percentiles],
        "converged_samples": interval.samples,
    }


def _sensitivity(entry) -> dict[str, Any]:
    document = {
        "input": entry.input,
        "kind": entry.kind,
        "unit": entry.unit,
        "sd": _number(entry.sd),
        "derivative": _number(entry.derivative),
        "contribution": _number(entry.contribution),
    }
    if entry.check != "not checked":
        document["finite_difference_check"] = {
            "step": _number(entry.step),
            "forward_difference": _number(entry.forward_difference),
            "backward_difference": _number(entry.backward_difference),
            "relative_differences": [_number(v) for v in entry.relative_differences],
            "verdict": entry.check,
            "note": entry.check_note,
        }
    return document


def _output(sensitivities, unit: str) -> dict[str, Any] | None:
    if sensitivities is None:
        return None
    top = sensitivities.most_sensitive
    ordered = sorted(
        sensitivities.inputs,
        key=lambda e: -e.contribution if math.isfinite(e.contribution) else 0.0,
    )
    return {
        "unit": unit,
        "linearised_sd": _number(sensitivities.linearised_sd),
        "most_sensitive_input": _sensitivity(top) if top is not None else None,
        "active_constraints": sensitivities.active_constraints,
        "fixed_variables": sensitivities.active_bounds,
        "cpu_s": sensitivities.cpu_s,
        "note": sensitivities.note,
        "inputs": [_sensitivity(e) for e in ordered],
    }


def recommendation_document(study, head: dict[str, Any]) -> dict[str, Any]:
    """The recommendation.yaml mapping (the header, then the study; SI, unit in the key)."""
    optimum, band, fastest = study.optimum, study.band, study.min_swing
    records = study.records
    statuses = [r.status for r in records]
    friction_top = study.friction_sensitivity.most_sensitive
    minimum_top = (
        study.min_swing_sensitivity.most_sensitive if study.min_swing_sensitivity else None
    )
    document = dict(head)
    document.update(
        {
            "converged": bool(study.converged),
            "recommendation": {
                "optimal_friction_Nm": optimum.friction_Nm,
                "optimal_friction_interval_Nm": _interval(study.friction_interval),
                "band_1pct_Nm": list(band.band_Nm),
                "band_1pct_open_ends": {"low": band.open_ends[0], "high": band.open_ends[1]},
                "share_of_samples_in_band": _number(study.share_in_band),
                "energy_J": optimum.energy_J,
                "criterion": optimum.criterion,
                "min_swing_s": fastest.duration_s if fastest is not None else None,
                "min_swing_interval_s": _interval(study.min_swing_interval),
                "min_swing_friction_Nm": study.min_swing_friction_Nm,
                "measured_swing_s": study.prepared.targets.duration_s,
                "fastest_measured_swing_s": study.prepared.targets.fastest_swing_s,
                "most_sensitive_input": {
                    "optimal_friction": friction_top.input if friction_top else None,
                    "min_swing": minimum_top.input if minimum_top else None,
                },
                "linearised_sd": {
                    "optimal_friction_Nm": _number(study.friction_sensitivity.linearised_sd),
                    "min_swing_s": _number(study.min_swing_sensitivity.linearised_sd)
                    if study.min_swing_sensitivity
                    else None,
                },
            },
            "samples": {
                "requested": study.samples_requested,
                "seed": study.seed,
                "converged": statuses.count("converged"),
                "partly_converged": statuses.count("partly converged"),
                "not_converged": statuses.count("not converged"),
                "invalid_inputs": statuses.count("invalid inputs"),
                "infeasible": study.rejected_samples,
                "rejection": (
                    "a sample whose free-friction problem fails from the warm start and which"
                    " IPOPT then finds infeasible from the cold start is rejected: its model"
                    " cannot perform the measured swing at any friction (no minimum swing is"
                    " solved for it)"
                ),
                "method": (
                    "seeded Monte-Carlo sampling (numpy default_rng(seed)) of the fit parameters"
                    " N(estimate, covariance scaled to the reported SDs) truncated to the fit's"
                    " bounds, each muscle's own part N(0, SD²), the targets as a Gaussian with"
                    " the swings' sample covariance (the whole redrawn where outside the"
                    " bounds); each sample the nominal NLP with its"
                    " bounds, warm-started from the nominal optimum (cold retry), re-simulated"
                    " with its own model"
                ),
                "interval": "5-95 % percentiles of the converged samples' optima",
                "band_share": "share of the converged samples whose optimal friction lies in the"
                " nominal 1 % band",
                "cpu_s_per_sample": _number(
                    np.mean([r.cpu_s for r in records]) if records else math.nan
                ),
            },
            "inputs": {
                "sources": dict(study.inputs.sources),
                "list": [
                    {"name": d.name, "kind": d.kind, "unit": d.unit, "sd": d.sd}
                    for d in study.inputs.directions
                ],
            },
            "sensitivities": {
                "method": (
                    "implicit-function theorem on IPOPT's barrier KKT system at the nominal"
                    " optimum (tol 1e-9; sIPOPT form), exact Hessian and Jacobian; each input's"
                    " bound derivatives by central differences of the rebuilt problem's NLP"
                    " bounds; the most sensitive input (largest |derivative| x SD) checked"
                    " against forward and backward differences of re-solves at +-0.01 SD"
                ),
                "optimal_friction": _output(study.friction_sensitivity, "N·m"),
                "min_swing": _output(study.min_swing_sensitivity, "s"),
            },
            "nominal": {
                "friction_optimum": optimum.summary(),
                "multistart": study.multistart.to_dict(),
                "band_search": {
                    "method": (
                        "root finding on the fixed-friction optima: quadratic steps, then the"
                        " secant on sqrt(E - E*); edge within 5 % of the threshold's excess"
                    ),
                    "solves": [
                        {"friction_Nm": f, "criterion": _number(c), "ipopt_success": ok}
                        for f, c, ok in band.points
                    ],
                    "ipopt_iterations": band.iterations,
                    "edges_resimulated": list(band.edges_resimulated),
                },
                "min_swing": fastest.summary() if fastest is not None else None,
            },
            "swing_settings": study.settings.to_dict(),
            "targets": study.prepared.targets.to_dict(),
            "timing": {
                "cpu_s": study.cpu_s,
                "cpu_this_process_s": _number(study.cpu_own_s),
                "cpu_this_process_by_stage_s": dict(study.stage_cpu_s),
                "samples_solved_in_this_process": sum(
                    1 for r in records if r.process_id == os.getpid()
                ),
                "wall_s": study.wall_s,
                "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
            },
            "context": dict(study.prepared.context),
            "notes": list(study.notes)
            + study.prepared.case.all_notes()
            + list(study.prepared.notes),
        }
    )
    return document


def samples_table(study) -> dict[str, list]:
    """One row per sample: status, both optima, iterations, CPU time, every input's deviation
    from its nominal value (column ``delta <input> [unit]``)."""
    records = study.records
    table: dict[str, list] = {
        "sample": [r.index + 1 for r in records],
        "status": [r.status for r in records],
        "optimal_friction_Nm": [r.friction_Nm for r in records],
        "criterion": [r.criterion for r in records],
        "energy_J": [r.energy_J for r in records],
        "friction_iterations": [r.friction_iterations for r in records],
        "min_swing_s": [r.min_swing_s for r in records],
        "min_swing_iterations": [r.min_swing_iterations for r in records],
        "cpu_s": [r.cpu_s for r in records],
        "note": [r.note for r in records],
    }
    for k, direction in enumerate(study.inputs.directions):
        table[f"delta {direction.name} [{direction.unit}]"] = [
            float(r.amounts[k]) if k < len(r.amounts) else math.nan for r in records
        ]
    return table


def recommendation_figure(study):
    """Sampled optimal frictions and minimum swings against the nominal ones (band, interval),
    and the largest contributions |∂/∂input| × SD to each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 3, figsize=(13.5, 4.2))
    rng = np.random.default_rng(0)  # jitter of the strip plots only

    def strip(axis, values, nominal, interval, label, unit):
        values = np.asarray([v for v in values if math.isfinite(v)])
        if values.size:
            axis.plot(
                values,
                rng.uniform(-0.3, 0.3, values.size),
                "o",
                color="tab:blue",
                alpha=0.6,
                label=f"samples ({values.size} converged)",
            )
        axis.axvline(nominal, color="black", lw=2, label=f"nominal {nominal:.3g} {unit}")
        if interval is not None:
            axis.axvspan(
                interval.low,
                interval.high,
                color="tab:blue",
                alpha=0.12,
                label=f"5–95 % {interval.low:.3g}–{interval.high:.3g} {unit}",
            )
        axis.set_yticks([])
        axis.set_ylim(-1.2, 1.2)
        axis.set_xlabel(f"{label} [{unit}]")
        axis.grid(alpha=0.3, axis="x")

    friction_axis, swing_axis, bars = axes
    low, high = study.band.band_Nm
    friction_axis.axvspan(
        low, high, ymin=0.0, ymax=0.15, color="tab:green", alpha=0.5, label="nominal 1 % band"
    )
    strip(
        friction_axis,
        [r.friction_Nm for r in study.records],
        study.optimum.friction_Nm,
        study.friction_interval,
        "optimal knee friction",
        "N·m",
    )
    share = study.share_in_band
    friction_axis.set_title(
        "Optimal friction under the uncertain inputs"
        + (f"\n{100 * share:.0f} % of samples in the 1 % band" if share is not None else "")
    )
    friction_axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2)
    if study.min_swing is not None:
        strip(
            swing_axis,
            [r.min_swing_s for r in study.records],
            study.min_swing.duration_s,
            study.min_swing_interval,
            "minimum swing",
            "s",
        )
        swing_axis.set_title(f"Minimum swing at {study.min_swing_friction_Nm:g} N·m")
        swing_axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2)
    else:
        swing_axis.set_axis_off()
    rows = []
    for sensitivities, label in (
        (study.friction_sensitivity, "friction"),
        (study.min_swing_sensitivity, "min swing"),
    ):
        if sensitivities is None or sensitivities.linearised_sd <= 0:
            continue
        for entry in sensitivities.inputs:
            if math.isfinite(entry.contribution):
                share = entry.contribution / sensitivities.linearised_sd
                rows.append((label, entry.input, share))
    rows.sort(key=lambda row: -row[2])
    rows = rows[:CONTRIBUTIONS_SHOWN][::-1]
    colours = {"friction": "tab:green", "min swing": "tab:orange"}
    bars.barh(
        range(len(rows)),
        [r[2] for r in rows],
        color=[colours[r[0]] for r in rows],
    )
    bars.set_yticks(range(len(rows)))
    bars.set_yticklabels([f"{r[1]} ({r[0]})" for r in rows], fontsize=7)
    bars.set_xlabel("|∂output/∂input| × SD / first-order SD of the output")
    bars.set_title("Most influential inputs (NLP sensitivities)")
    bars.grid(alpha=0.3, axis="x")
    figure.tight_layout()
    return figure


def write_recommendation_report(study, plots: bool = True) -> list[Path]:
    """recommendation.yaml, recommendation_samples.csv and (``plots``) recommendation.png in
    the case's output folder; returns the paths written."""
    case = study.prepared.case
    folder = Path(case.out_folder)
    settings = {
        "samples": study.samples_requested,
        "seed": study.seed,
        "mesh_intervals": study.settings.mesh_intervals,
        "starts": len(study.multistart.solutions),
    }
    head = case_header("recommend", case, settings)
    paths = [write_yaml(folder / YAML_FILE, recommendation_document(study, head))]
    paths.append(write_csv(folder / SAMPLES_FILE, samples_table(study)))
    if plots:
        paths.append(write_figure(folder / FIGURE_FILE, recommendation_figure(study)))
    return paths
