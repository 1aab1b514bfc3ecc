"""``tfswing recommend SUBJECT [--samples N] [--seed S]``: the knee friction to recommend, with
its uncertainty.

Parse → case (``cli.common.open_case``) → ``study.uncertainty.recommend`` (the optimal
friction, its 1 % band and the minimum swing at the friction setting; the fit's parameter
covariance and the trials' spread sampled, each sample warm-started from the nominal optimum;
NLP sensitivities checked against re-solves) → ``report.recommendation``
(``recommendation.yaml``, ``recommendation_samples.csv``, ``recommendation.png`` in
``--out/<subject id>/``) → summary.

Exit codes: 0 the nominal optimum converged (samples without a converged solution are counted
and reported); 1 the nominal optimum did not converge; 2 bad input or options.
"""

from __future__ import annotations

from pathlib import Path

import click

from tfcli.cli.common import echo_notes, open_case, out_option, parameter_line, solver_options
from tfcli.cli.progress import Progress
from tfcli.report.recommendation import OUTPUTS
from tfcli.study.uncertainty import DEFAULT_SAMPLES, DEFAULT_STARTS


@click.command("recommend")
@click.argument("subject", type=click.Path(exists=True, file_okay=False, path_type=Path))
@out_option
@click.option(
    "--samples",
    type=int,
    default=DEFAULT_SAMPLES,
    show_default=True,
    help="Monte-Carlo samples of the fitted parameters and measured targets (0: none).",
)
@click.option(
    "--starts",
    type=int,
    default=DEFAULT_STARTS,
    show_default=True,
    help="Starts of the nominal optimum (straight and measured joint path first).",
)
@solver_options(seed_help="Seed of the sampling and of the random starts.")
def recommend(
    subject: Path,
    out: Path,
    samples: int,
    seed: int,
    starts: int,
    mesh: int,
    fitted: Path | None,
    no_plots: bool,
    quiet: bool,
    no_cache: bool,
) -> None:
    """The knee friction to recommend, with an interval from the fit and the trials' spread."""
    from tfcli.report.recommendation import write_recommendation_report
    from tfcli.study import uncertainty

    uncertainty.check_options(samples, starts, mesh)  # before loading
    case = open_case(subject, out, fitted=fitted, outputs=OUTPUTS)
    progress = Progress(enabled=not quiet)
    study = uncertainty.recommend(
        case,
        samples=samples,
        seed=seed,
        mesh=mesh,
        starts=starts,
        cache=not no_cache,
        progress=progress,
    )
    progress.done()
    paths = write_recommendation_report(study, plots=not no_plots)
    sid = case.id
    optimum, band = study.optimum, study.band
    click.echo(
        f"{sid}: recommended knee friction {optimum.friction_Nm:.2f} N·m"
        f" (muscle metabolic energy {optimum.energy_J:.3f} J over the"
        f" {optimum.duration_s:.3f} s swing)"
    )
    open_ends = [name for name, flag in zip(("low", "high"), band.open_ends) if flag]
    suffix = f" (open at the {' and '.join(open_ends)} end)" if open_ends else ""
    click.echo(f"  1 % band            {band.band_Nm[0]:.2f}–{band.band_Nm[1]:.2f} N·m{suffix}")
    interval = study.friction_interval
    if interval is not None:
        rejected = study.rejected_samples
        click.echo(
            f"  5–95 % interval     {interval.low:.2f}–{interval.high:.2f} N·m (median"
            f" {interval.median:.2f}; {interval.samples} of {study.samples_requested} samples"
            " converged" + (f", {rejected} ruled out by the measured swing)" if rejected else ")")
        )
    if study.share_in_band is not None:
        click.echo(
            f"  in the 1 % band     {100 * study.share_in_band:.0f} % of the samples' optima"
        )
    if study.min_swing is not None:
        line = f"  minimum swing       {study.min_swing.duration_s:.3f} s"
        if study.min_swing_interval is not None:
            i = study.min_swing_interval
            line += f" (5–95 % {i.low:.3f}–{i.high:.3f} s)"
        line += f" at {study.min_swing_friction_Nm:g} N·m"
        click.echo(line)
    for label, sensitivities, unit in (
        ("friction", study.friction_sensitivity, "N·m"),
        ("min swing", study.min_swing_sensitivity, "s"),
    ):
        top = sensitivities.most_sensitive if sensitivities is not None else None
        if top is None:
            continue
        check = top.check
        if top.relative_differences:
            worst = max(top.relative_differences)
            check += f", finite differences within {100 * worst:.1f} %"
        click.echo(
            f"  most sensitive ({label}): {top.input} — {top.derivative:.3g} {unit} per {top.unit},"
            f" ±{top.contribution:.2g} {unit} per SD ({check})"
        )
    click.echo(
        f"  CPU time            {study.cpu_s:.1f} s ({study.cpu_own_s:.1f} s in this process,"
        f" the rest in its sampling worker); wall {study.wall_s:.1f} s"
    )
    line = parameter_line(case)
    if line:
        click.echo(f"  Hill parameters     {line}")
    echo_notes(study.notes + case.all_notes() + study.prepared.notes)
    click.echo(f"  wrote {', '.join(str(p) for p in paths)}")
