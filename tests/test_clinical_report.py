"""The clinical page's facts, words and figures (issue 15 items 3–5), from a subject's output
folder written with known values (tests/report_outputs.py)."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import report_outputs as known

from tfcli.batch.steps import split_notes
from tfcli.report.clinical import (
    UNCERTAINTY_PENDING,
    Patient,
    patient_from_subject,
    provenance_lines,
    read_clinical_facts,
    recommendation_sentences,
)
from tfcli.report.findings import fit_findings, min_swing_findings
from tfcli.report.html import ReportContent, ReportStep, render_report
from tfcli.report.summary import SubjectSummary, summary_rows, write_summary_csv
from tfcli.report.swing_figures import energy_at, energy_curve_figure, swing_comparison_figure

ROOT = Path(__file__).resolve().parents[1]
PATIENT = Patient(
    id="TF01",
    amputee=True,
    side="right",
    sex="male",
    age_years=19,
    height_m=1.73,
    mass_kg=55.0,
    residual_length_m=0.18,
    device="pneumatic",
    friction_setting_Nm=known.PREFERRED_NM,
    shank_foot_mass_kg=2.2,
    tried_frictions_Nm=known.TRIED_NM,
)


def facts(tmp_path, **options):
    names = known.write_outputs(tmp_path / "TF01", **options)
    return read_clinical_facts(tmp_path / "TF01", set(names), PATIENT)


def test_facts_are_read_back_from_the_step_outputs(tmp_path):
    found = facts(tmp_path)
    friction = found.friction
    assert friction.converged and friction.optimal_Nm == pytest.approx(known.OPTIMUM_NM, abs=1e-12)
    assert friction.band_Nm == pytest.approx(
        (known.OPTIMUM_NM - known.HALF_BAND_NM, known.OPTIMUM_NM + known.HALF_BAND_NM), abs=1e-12
    )
    assert friction.tried_Nm == known.TRIED_NM and friction.preferred_Nm == known.PREFERRED_NM
    assert len(friction.sweep_frictions_Nm) == 30 and np.isnan(friction.sweep_energies_J[-1])
    assert found.min_swing.min_swing_s == pytest.approx(known.MIN_SWING_S, abs=1e-12)
    assert found.kinematics.duration_s == pytest.approx(known.MEASURED_SWING_S, abs=1e-12)
    assert found.kinematics.swings == 5 and found.kinematics.trials_skipped == (
        "normal06: no heel strike after toe-off",
    )
    assert found.fit.r2 == pytest.approx(known.FIT_R2, abs=1e-12) and found.problems == ()


def test_preferred_setting_inside_and_outside_the_band(tmp_path):
    inside = facts(tmp_path / "in", preferred_Nm=1.2).friction
    outside = facts(tmp_path / "out", preferred_Nm=2.1).friction
    assert inside.preferred_in_band is True and outside.preferred_in_band is False
    # on the edges of the band (1.15 and 1.51 N·m) the setting is inside
    edge = facts(tmp_path / "edge", preferred_Nm=known.OPTIMUM_NM + known.HALF_BAND_NM).friction
    assert edge.preferred_in_band is True
    headline, words = recommendation_sentences(inside)
    text = " ".join(words)
    assert headline == "Recommended knee friction: 1.33 N·m"
    assert "Any setting from 1.15 to 1.51 N·m costs at most 1 % more muscle energy" in text
    assert "The preferred setting 1.20 N·m lies inside the 1 % band" in text
    # tried settings placed on the curve with their energy relative to the optimum
    relative = 100 * (known.energy_J(0.7) / known.ENERGY_J - 1)
    assert f"0.70 N·m ({relative:+.1f} %)" in text or "0.70 N·m (+" in text
    _, words = recommendation_sentences(outside)
    assert any("lies outside the 1 % band" in w and "lower friction" in w for w in words)


def test_energy_interpolated_on_the_curve_within_the_sweep_spacing(tmp_path):
    friction = facts(tmp_path).friction
    # exact at sweep points and at the optimum; between them linear interpolation of a
    # parabola overestimates by at most k·h²/4·E0 (h = 5/29 N·m spacing)
    spacing = 5.0 / 29
    bound = known.ENERGY_J * 0.01 / known.HALF_BAND_NM**2 * spacing**2 / 4
    for value in (0.3, 0.7, 1.2, 2.1, 3.5):
        assert friction.energy_at(value) == pytest.approx(known.energy_J(value), abs=bound + 1e-9)
    assert friction.energy_at(friction.sweep_frictions_Nm[3]) == pytest.approx(
        known.energy_J(friction.sweep_frictions_Nm[3]), abs=1e-9
    )
    assert friction.energy_at(4.9) is None  # beyond the largest friction with a solution
    assert energy_at((1.0, 2.0), (float("nan"), 3.0), 1.5) is None


def test_stale_and_unreadable_files_never_speak_for_a_step(tmp_path):
    names = known.write_outputs(tmp_path / "S")
    # a friction.yaml left from an earlier run, when optimise-friction failed in this one
    trusted = {name for name in names if not name.startswith("friction")}
    found = read_clinical_facts(tmp_path / "S", trusted)
    assert found.friction is None and found.min_swing is not None
    (tmp_path / "S" / "min_swing.yaml").write_text("converged: [unclosed\n")
    found = read_clinical_facts(tmp_path / "S", set(names))
    assert found.min_swing is None
    assert len(found.problems) == 1 and "could not read min_swing.yaml" in found.problems[0]


def test_minimum_swing_longer_than_measured_is_a_warning_not_a_result():
    # TF02 before issue 14: shortest 0.448 s against a measured 0.417 s
    [warning] = min_swing_findings(0.448, 0.417, None)
    assert (
        "0.448 s" in warning and "longer than the measured normal-speed swing (0.417 s)" in warning
    )
    [warning] = min_swing_findings(0.44, 0.48, 0.43)
    assert "fastest measured swing (0.430 s)" in warning
    assert min_swing_findings(0.41, 0.48, 0.43) == []
    assert min_swing_findings(0.4175, 0.417, None) == []  # within the 1 ms tolerance
    assert min_swing_findings(None, 0.417, None) == []
    assert fit_findings(0.62) and fit_findings(0.95) == [] and fit_findings(None) == []


def test_page_with_a_contradiction_is_never_green(tmp_path):
    found = facts(tmp_path, min_swing_s=0.49)
    steps = (
        ReportStep("kinematics", "ok", "5 swings"),
        ReportStep(
            "min-swing",
            "up_to_date",
            "shortest swing 0.490 s",
            values={"converged_min_swing": True},
        ),
    )
    page = render_report(
        ReportContent("TF01", "/s/TF01", "2026-01-01T00:00:00+00:00", steps, clinical=found)
    )
    assert "banner good" not in page and "banner warn" in page
    assert "shortest swing the model finds (0.490 s) is longer than the measured" in page
    assert "<span class='warn'>Longer than a swing the subject walked" in page
    # the convergence flag of a step with a warning is not shown as a plain green yes
    assert "<td class='good'>yes</td>" not in page
    assert "yes (solver), but see this step&#x27;s warnings" in page


def test_recommendation_page_content_and_uncertainty_place(tmp_path):
    found = facts(tmp_path, provenance={"normal01": {"reader": "c3d", "units": "mm (stated)"}})
    steps = (ReportStep("optimise-friction", "ok", "optimum 1.33 N·m"),)
    page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=found))
    for text in (
        "Prosthetic knee setting — TF01",
        "pneumatic",
        "0.30, 0.70, 1.20, 2.10, 3.50 N·m",
        "Recommended knee friction: 1.33 N·m",
        "lies inside the 1 % band",
        "Shortest swing the model finds at 1.20 N·m: 0.410 s (measured: normal 0.477 s ± 0.006 s,"
        " fastest 0.430 s)",
        "0.990 (good)",
        "normal06: no heel strike after toe-off",
        "normal01: reader c3d, units mm (stated)",
        "Technical detail — TF01",
    ):
        assert text in page, text
    assert UNCERTAINTY_PENDING.split(":")[0] in page and "class='placeholder'" in page
    assert page.count('src="data:image/png;base64,') == 3
    with_interval = facts(tmp_path / "i", interval_Nm=(1.05, 1.6))
    page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=with_interval))
    assert "Uncertainty interval of the recommendation: 1.05–1.60 N·m." in page
    assert "class='placeholder'" not in page


def test_the_recommendations_interval_share_and_most_sensitive_input_reach_the_page(tmp_path):
    found = facts(tmp_path, recommendation=True)
    assert found.friction_interval_Nm == known.INTERVAL_NM
    recommendation = found.recommendation
    assert recommendation.share_in_band == known.SHARE_IN_BAND
    assert recommendation.min_swing_interval.low == known.MIN_SWING_INTERVAL_S[0]
    steps = (ReportStep("optimise-friction", "ok"), ReportStep("recommend", "ok"))
    page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=found))
    for text in (
        "the optimum of 16 samples of the fitted muscles and the measured swings lies between"
        " 1.02 and 1.61 N·m (5–95 %, median 1.31 N·m); 44 % of them lie in the 1 % band.",
        "Most sensitive to the psoas&#x27; maximal force: ±0.12 N·m per SD.",
        "Sampled 5–95 %: 0.396–0.427 s; most sensitive to the measured largest knee extension"
        " velocity: ±0.004 s per SD.",
    ):
        assert text in page, text
    assert "class='placeholder'" not in page
    # the energy figure draws the interval (a bar beside the band; its label in the legend)
    assert page.count('src="data:image/png;base64,') == 3
    from tfcli.report.cohort import cohort_row

    row = cohort_row(SubjectSummary("TF01", "/s", {"recommend": "ok"}), found, "r.html")
    assert row.interval_Nm == known.INTERVAL_NM


def test_samples_the_measured_swing_ruled_out_are_said_in_plain_words(tmp_path):
    from dataclasses import replace

    from tfcli.report.clinical import uncertainty_sentences

    found = facts(tmp_path, recommendation=True)
    sentences, computed = uncertainty_sentences(found.recommendation)
    assert computed and not any("ruled out" in s for s in sentences)
    rejected = replace(found.recommendation, samples_rejected=3)
    sentences, computed = uncertainty_sentences(rejected)
    assert computed and (
        "3 of the 16 samples were ruled out: with their muscle values the model cannot make the"
        " swing this person was measured making." in sentences
    )


def test_without_recommendation_yaml_the_page_says_the_interval_was_not_computed(tmp_path):
    found = facts(tmp_path)
    assert found.recommendation is None and found.friction_interval_Nm is None
    for status, words in (
        (None, "not computed (the recommend step did not run"),
        ("failed", "not computed (the recommend step failed"),
        ("skipped", "not computed (the recommend step was not run: a step it needs failed)"),
    ):
        steps = (ReportStep("optimise-friction", "ok"),)
        if status is not None:
            steps += (ReportStep("recommend", status),)
        page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=found))
        assert words in page and "class='placeholder'" in page, status
        assert "The optimum under other muscle costs" not in page


def test_the_interval_is_drawn_even_when_it_leaves_out_the_nominal_optimum():
    frictions = tuple(np.linspace(0, 5, 30))
    figure = energy_curve_figure(
        frictions,
        tuple(known.energy_J(f) for f in frictions),
        (known.OPTIMUM_NM, known.ENERGY_J),
        (1.15, 1.51),
        interval_Nm=(1.4, 1.9),  # a median above the optimum: an error bar would refuse it
    )
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert "5–95 % of the sampled optima: 1.40–1.90 N·m" in labels


def test_inputs_in_plain_words():
    from tfcli.report.clinical import input_in_words

    assert input_in_words("own max_isometric_force_N of psoas") == "the psoas' maximal force"
    assert (
        input_in_words("own tendon_slack_length_m of gluteus_maximus_straight")
        == "the gluteus maximus straight's tendon slack length"
    )
    assert (
        input_in_words("fit: optimal_fiber_length_m[hamstrings]")
        == "the hamstrings' optimal fibre length (fitted)"
    )
    assert input_in_words("fit: specific_tension_N_per_cm2") == (
        "the muscles' specific tension (fitted)"
    )
    assert (
        input_in_words("thigh angular velocity at heel strike", "measured target")
        == "the measured thigh angular velocity at heel strike"
    )


def test_the_optimum_under_other_muscle_costs_is_a_table_on_page_two(tmp_path):
    found = facts(tmp_path, objectives=True)
    assert [row.name for row in found.objectives] == [o[0] for o in known.OBJECTIVES]
    steps = (ReportStep("optimise-friction", "ok"), ReportStep("objectives", "ok"))
    page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=found))
    heading = page.index("<h2>The optimum under other muscle costs</h2>")
    assert heading > page.index("Technical detail — TF01")  # page 2
    table = page[heading : page.index("</table>", heading)]
    assert table.count("<tr>") == 1 + len(known.OBJECTIVES)
    for text in ("metabolic energy (Umberger 2010)", "1.84 N·m", "1.03–2.04 N·m", "2.59 N·m"):
        assert text in table, text


def test_failed_optimisation_says_so_in_plain_words(tmp_path):
    found = facts(tmp_path, friction_converged=False)
    steps = (ReportStep("optimise-friction", "failed", "did not converge"),)
    page = render_report(ReportContent("TF01", "/s", "2026-01-01", steps, clinical=found))
    assert "No friction recommendation: the optimisation did not converge." in page
    assert "Recommended knee friction" not in page


def test_patient_of_the_bundled_tf01():
    from tfcli.io.loader import load_subject

    patient = patient_from_subject(load_subject(ROOT / "subjects" / "TF01"))
    assert patient.amputee and patient.device == "pneumatic" and patient.side == "right"
    # the seed paper's subject (000, Figure 3): walked at five settings, preferred 1.2 N·m
    assert patient.friction_setting_Nm == 1.2 and patient.preferred_friction_Nm == 1.2
    assert patient.tried_frictions_Nm == (0.3, 0.7, 1.2, 2.1, 3.5)
    assert patient.residual_length_m == pytest.approx(0.18, abs=1e-12)


def test_provenance_summary_of_any_layout():
    lines = provenance_lines(
        {"walk01": {"reader": "c3d", "units": "mm", "gaps_filled": 3, "plates": {"1": "right"}}}
    )
    assert lines == ("walk01: reader c3d, units mm, gaps filled 3",)
    assert provenance_lines(None) == () and provenance_lines(["x"]) == ()
    # the layout kinematics.yaml has: the file, frame counts and the module are left out
    # the layout kinematics.yaml has: the file, frame counts and the module are left out, and
    # trials with the same facts share a line
    c3d = {
        "file": "normal01.c3d",
        "reader": "C3D (tfcli.io.c3d_files, the c3d package)",
        "frames": 157,
        "rate_Hz": 200.0,
        "first_frame": 1,
        "units": "mm",
        "units_source": "POINT:UNITS 'mm  '",
        "axes": {"vertical": "+Z"},
        "max_gap_filled_s": 0.1,
        "events_requested": "file",
    }
    lines = provenance_lines(
        {
            "normal01": c3d,
            "normal02": dict(c3d, file="normal02.c3d", frames=159),
            "normal03": dict(c3d, reader="tfswing CSV (tfcli.io.csv_trials)"),
        }
    )
    assert lines == (
        "normal01, normal02: reader C3D, rate Hz 200, units mm, max gap filled s 0.1",
        "normal03: reader tfswing CSV, rate Hz 200, units mm, max gap filled s 0.1",
    )


def test_every_note_reaches_the_warnings_or_notes_and_summary_csv(tmp_path):
    warnings, notes = split_notes(
        ["warning: reference Hill parameters", "excitation pattern piazza-delp-1996", "warning: x"],
        ["the shortest swing … is longer"],
    )
    assert warnings == ["reference Hill parameters", "x", "the shortest swing … is longer"]
    assert notes == ["excitation pattern piazza-delp-1996"]
    summary = SubjectSummary(
        "TF02",
        "/s/TF02",
        {"min-swing": "ok", "fit": "not_applicable"},
        {"min_swing_s": 0.448, "converged_min_swing": True},
        warnings=["min-swing: the shortest swing is longer", "min-swing: normal did not converge"],
        notes=["kinematics: 1 swing left out"],
    )
    [row] = summary_rows([summary], ["fit", "min-swing"])
    assert row["fit_status"] == "not_applicable" and row["warning_count"] == 2
    assert row["warnings"] == (
        "min-swing: the shortest swing is longer | min-swing: normal did not converge"
    )
    assert row["notes"] == "kinematics: 1 swing left out"
    path = write_summary_csv(tmp_path / "summary.csv", [summary], ["fit", "min-swing"])
    header = path.read_text().splitlines()[0].split(",")
    assert header[-4:] == ["total_time_s", "warning_count", "warnings", "notes"]


def _overlap(a, b) -> bool:
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


@pytest.mark.parametrize("which", ["energy", "swing"])
def test_legends_never_cover_the_data(which):
    if which == "energy":
        frictions = tuple(np.linspace(0, 5, 30))
        figure = energy_curve_figure(
            frictions,
            tuple(known.energy_J(f) for f in frictions),
            (known.OPTIMUM_NM, known.ENERGY_J),
            (1.15, 1.51),
            4.2,
            known.TRIED_NM,
            known.PREFERRED_NM,
        )
    else:
        swing = known._swing(0.48)
        measured = dict(swing, hip_flexion_rad_sd=0 * swing["time_s"] + 0.03)
        figure = swing_comparison_figure(
            swing["time_s"], swing["hip_flexion_rad"], swing["knee_flexion_rad"], measured, "t"
        )
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    [legend] = figure.legends
    box = legend.get_window_extent(renderer)
    for axis in figure.axes:
        assert not _overlap(box, axis.get_window_extent(renderer))
    assert len(legend.get_texts()) >= 3


def test_no_ankle_for_a_rigid_prosthetic_foot():
    from tfcli.report.kinematics import kinematics_figure

    phase = np.linspace(0, 100, 11)
    names = ("hip_flexion_rad", "knee_flexion_rad", "ankle_dorsiflexion_rad")
    velocities = ("hip_velocity_rad_s", "knee_velocity_rad_s", "ankle_velocity_rad_s")
    curves = {name: np.sin(phase / 30) for name in names + velocities}
    kinematics = SimpleNamespace(
        phase_percent=phase,
        mean=curves,
        sd={name: 0 * phase + 0.01 for name in curves},
        swings=[SimpleNamespace(curves=curves)],
        duration_s=SimpleNamespace(mean=0.48),
    )
    rigid = kinematics_figure(kinematics, "t", rigid_foot=True)
    intact = kinematics_figure(kinematics, "t")
    labels = [axis.get_ylabel() for axis in rigid.axes]
    assert len(rigid.axes) == 4 and not any("ankle" in label for label in labels)
    assert len(intact.axes) == 6


def test_no_paper_numbering_jargon_in_what_the_reader_sees():
    """Titles, help texts and outputs name the paper or the figure's meaning, never "seed 00x"."""
    offenders = []
    for folder in ("report", "batch", "cli"):
        for path in sorted((ROOT / "tfcli" / folder).glob("*.py")):
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if re.search(r"seed[ _]00\d", line, flags=re.IGNORECASE):
                    offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert offenders == []


def test_cohort_rows_say_what_each_subject_got(tmp_path):
    from tfcli.report.cohort import cohort_row, render_cohort

    tf01 = facts(tmp_path / "a")
    tf02 = facts(tmp_path / "b", min_swing_s=0.448, measured_swing_s=0.417, fit_r2=0.62)
    statuses = {"fit": "ok", "optimise-friction": "ok", "min-swing": "ok"}
    rows = [
        cohort_row(SubjectSummary("TF01", "/s", statuses), tf01, "TF01/report.html"),
        cohort_row(
            SubjectSummary("TF02", "/s", dict(statuses, inverse="failed"), warnings=["w1", "w2"]),
            tf02,
            "TF02/report.html",
        ),
        cohort_row(
            SubjectSummary("HEALTHY01", "/s", {"optimise-friction": "not_applicable"}),
            read_clinical_facts(tmp_path / "none"),
            "HEALTHY01/report.html",
        ),
    ]
    assert rows[0].flags == () and rows[0].preferred_in_band is True
    assert rows[1].flags == (
        "failed: inverse",
        "shortest swing longer than measured",
        "poor muscle fit (R² 0.62)",
    )
    assert rows[1].warning_count == 2 and rows[2].limb == "intact"
    page = render_cohort(rows, "2026-01-01")
    assert page.count("<tr>") == 4 and '<a href="TF02/report.html">TF02</a>' in page
    assert "1.15–1.51 N·m" in page and "(in band)" in page and "2 warnings" in page
    assert (
        page.count("not applicable") == 5
    )  # HEALTHY01: friction, band, interval, preferred, swing


def test_no_model_swing_at_the_subjects_own_setting_is_a_warning(tmp_path):
    # TF02: the subject walks at 0.8 N·m, where no fixed-friction solve converged
    from tfcli.report.findings import preferred_setting_findings

    frictions = (0.0, 0.5, 1.0, 1.5, 2.0)
    energies = (float("nan"), float("nan"), float("nan"), 20.0, 15.0)
    [warning] = preferred_setting_findings(0.8, frictions, energies)
    assert "own setting 0.80 N·m the model finds no swing" in warning
    assert preferred_setting_findings(1.8, frictions, energies) == []
    assert preferred_setting_findings(3.0, frictions, energies) == []  # beyond the range solved
    found = facts(tmp_path, preferred_Nm=4.5)  # the synthetic sweep has no solution above 4.2
    assert list(found.findings_by_step()) == ["optimise-friction"]
    _, words = recommendation_sentences(found.friction)
    assert any(
        "where the model finds no swing that reaches the measured heel strike" in w for w in words
    )
    steps = (
        ReportStep("fit", "ok", "", warnings=("a fit warning",)),
        ReportStep("optimise-friction", "ok"),
    )
    content = ReportContent("TF02", "/s", "2026-01-01", steps, clinical=found)
    # the contradiction comes first, before the other warnings
    assert content.warnings()[0].startswith(
        "optimise-friction: at the subject's own setting 4.50 N·m"
    )
    assert content.warnings()[1] == "fit: a fit warning"
