"""Benchmark of the swing optimal control (issues 7 and 13; DESIGN.md §9 bars).

Usage: python benchmarks/bench_ocp.py [--repeats N] [--mesh N] [--sweep N] [--workers N]
       [--compile auto|off] [--subject TF01|TF02|dev] [--out DIR] [--no-moco]

Model (``--subject``): a bundled subject (default TF01; Hill parameters from
``OUT/<id>/muscles.yaml`` of ``tfswing fit``, fitted first into ``--out`` when absent), or
``dev``: the code-built six-muscle, pneumatic-knee model of
``tests/data/moco_reference/reference_model.py`` with the targets of its own forward
simulation (a 0.416 s swing).

Stages (median of ``--repeats`` where a stage is repeated), each with its wall time, its CPU
time (this process and its forked workers) and its IPOPT iterations:
- ``build friction NLP``: transcription + IPOPT instance (per-point kernels compiled or
  taken from the cache);
- ``one friction OCP``: the free-friction problem from start 1's guess, re-simulation
  included — bar ≤ 0.8 s (build + solve);
- ``multi-start``: the command's 3 starts (on ``--workers`` processes);
- ``coarse sweep + feasibility``: ``--sweep`` fixed frictions over 0–5 N·m warm-started
  outwards from the optimum, the upward chain going on to the largest feasible friction
  (``friction_sweep``, the two chains on ``--workers`` processes), each re-simulated;
- ``band edges``: the root bracketing of the 1 % band's edges (``refine_band``);
  the sweep + band bar is ≤ 8 s;
- ``optimise_friction()``: the whole computation of the command, from a fresh NLP build
  (cached kernels), without its files and plots — bar ≤ 15 s for the whole command;
- ``min-swing``: the minimum-time problem solved from the normal-speed solution (its build
  shown separately) — bar ≤ 1 s; and the whole ``min_swing`` call (normal swing + 3 starts);
- ``Moco effort`` / ``Moco min-time``: our solve (+ build) of the reduced problems of
  ``benchmarks/moco_reference.py`` against the stored Moco solver time — bar ≥ 250×
  faster at equal objective (±2 %).
Which path evaluated the NLP functions (compiled C or the CasADi virtual machine) is printed.
Memory: the process's maximum resident set size after each stage.
On a shared machine wall times depend on the other processes' load (printed at the end):
compare CPU seconds and iterations then.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data" / "moco_reference"
# (stage, size, wall median [s], CPU median [s], iterations, max RSS [MB], bar)
ROWS: list[tuple[str, str, float, float, int | None, float, str]] = []


def _reference_model():
    """The development model, loaded by the tests' one loader (``tests/development_model.py``)."""
    sys.path.insert(0, str(REPO / "tests"))
    from development_model import reference

    return reference


def resident_MB() -> float:
    """The process's maximum resident set size so far [MB] (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def cpu_seconds() -> float:
    """User + system CPU time of this process and of its waited-for children [s] (the
    forked sweep and start workers are joined before a stage ends)."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    return total


def staged(label: str, size: str, function, repeats: int = 1, bar: str = "", iterations=None):
    """Run ``function`` ``repeats`` times; record the median wall and CPU time, the IPOPT
    iterations of the last run (``iterations(value)``) and the peak RSS after it.

    Memory is the process's maximum resident set size (it includes CasADi's and IPOPT's C++
    allocations, which tracemalloc does not see)."""
    walls, cpus, value = [], [], None
    for _ in range(repeats):
        clock, cpu = time.perf_counter(), cpu_seconds()
        value = function()
        walls.append(time.perf_counter() - clock)
        cpus.append(cpu_seconds() - cpu)
    count = None if iterations is None else int(iterations(value))
    ROWS.append(
        (
            label,
            size,
            statistics.median(walls),
            statistics.median(cpus),
            count,
            resident_MB(),
            bar,
        )
    )
    return value


def load_case(subject: str, out: Path):
    """(model, targets, label): the bundled subject (fitted first into ``out`` when
    ``out/<id>/muscles.yaml`` is absent), else the code-built model."""
    folder = REPO / "subjects" / subject
    if subject != "dev" and (folder / "subject.yaml").is_file():
        from tfcli.cli import main as cli_main
        from tfcli.study.case import load_case as load_subject_case
        from tfcli.study.swing import prepare_swing

        if not (out / subject / "muscles.yaml").is_file():
            try:
                cli_main(["fit", str(folder), "--out", str(out)])
            except SystemExit as exit_:
                if exit_.code not in (0, None):
                    raise
        prepared = prepare_swing(load_subject_case(folder, out, fit_on_demand=False))
        return prepared.model, prepared.targets, f"subjects/{subject} (fitted)"
    reference = _reference_model()
    model = reference.development_model()
    return model, reference.simulated_targets(model), "code-built 6-muscle pneumatic model"


def sweep_iterations(points) -> int:
    """IPOPT iterations summed over sweep points (every attempt of each)."""
    return sum(p.iterations for p in points)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--mesh", type=int, default=30)
    parser.add_argument("--sweep", type=int, default=None, help="default: the command's")
    parser.add_argument(
        "--subject", default="TF01", help="bundled subject id, or 'dev' for the code-built model"
    )
    parser.add_argument("--out", type=Path, default=REPO / "reports", help="fits are read here")
    parser.add_argument("--workers", type=int, default=2, help="processes (1 or 2)")
    parser.add_argument("--compile", default="auto", choices=("auto", "off"))
    parser.add_argument("--no-moco", action="store_true", help="skip the Moco comparison rows")
    args = parser.parse_args(argv)

    from tfcli.ocp import friction, min_swing, swing

    sweep_points = args.sweep or friction.SWEEP_POINTS
    model, targets, label = load_case(args.subject, args.out)
    settings = swing.SwingSettings(mesh_intervals=args.mesh, compile=args.compile)
    problem = swing.SwingProblem(model, targets, settings, friction_range=(0.0, 5.0))
    staged("build friction NLP", "", lambda: problem.collocation)
    size = problem.size()
    size_text = f"{size['variables']} var, {size['constraints']} con, N={args.mesh}"
    ROWS[-1] = (ROWS[-1][0], size_text, *ROWS[-1][2:])
    build_wall, build_cpu = ROWS[-1][2], ROWS[-1][3]
    first_guess = problem.start_guesses(1)[0]
    optimum = staged(
        "one friction OCP (solve + re-sim)",
        size_text,
        lambda: problem.solve(first_guess, label="bench"),
        args.repeats,
        iterations=lambda r: r.solution.iterations,
    )
    _, _, wall, cpu, count, memory, _ = ROWS[-1]
    ROWS.append(
        (
            "one friction OCP (build + solve)",
            size_text,
            build_wall + wall,
            build_cpu + cpu,
            count,
            memory,
            "bar ≤ 0.8 s",
        )
    )
    multistart = staged(
        f"multi-start (3 starts, {args.workers} processes)",
        size_text,
        lambda: problem.multistart(3, 0, workers=args.workers),
        iterations=lambda m: sum(s.solution.iterations for s in m.solutions),
    )
    optimum = multistart.best or optimum
    if not optimum.converged:
        print(f"optimum NOT converged: {optimum.failure_reason()}")
        return 1
    frictions = np.linspace(0.0, 5.0, sweep_points)
    search = friction.FeasibilitySearch(20.0, 0.05, 5.0 / max(sweep_points - 1, 1))
    coarse = staged(
        f"{sweep_points}-point sweep + feasibility limit",
        f"{sweep_points} × {size['variables']} var",
        lambda: friction.friction_sweep(
            problem, frictions, optimum, workers=args.workers, feasibility=search
        ),
        1,
        iterations=lambda s: sweep_iterations(s.points) + sweep_iterations(s.feasibility.probes),
    )
    sweep_wall, sweep_cpu = ROWS[-1][2], ROWS[-1][3]
    band_points, _ = staged(
        "band edges (root bracketing)",
        "",
        lambda: friction.refine_band(
            problem, coarse.points, coarse.solved, optimum, workers=args.workers
        ),
        1,
        iterations=lambda b: sweep_iterations(b[0]),
    )
    ROWS.append(
        (
            "  sweep + feasibility + band",
            "",
            sweep_wall + ROWS[-1][2],
            sweep_cpu + ROWS[-1][3],
            ROWS[-2][4] + ROWS[-1][4],
            ROWS[-1][5],
            "bar ≤ 8 s",
        )
    )
    whole = staged(
        "optimise_friction() (fresh build, no files)",
        size_text,
        lambda: friction.optimise_friction(
            model, targets, settings, sweep_points=sweep_points, sweep_workers=args.workers
        ),
        1,
        "bar ≤ 15 s (whole command)",
        iterations=lambda r: (
            sum(s.solution.iterations for s in r.multistart.solutions) + sweep_iterations(r.sweep)
        ),
    )

    fast = swing.SwingProblem(
        model, targets, settings, friction_range=(1.2, 1.2), free_duration=True
    )
    staged("build min-swing NLP", "", lambda: fast.collocation)
    fast_size = fast.size()
    fast_text = f"{fast_size['variables']} var, free t_f"
    ROWS[-1] = (ROWS[-1][0], fast_text, *ROWS[-1][2:])
    normal = problem.solve(optimum.solution, friction=1.2)
    first = swing.primal_guess(normal.solution)
    if fast.scaled_base:
        first.parameters[swing.TIME_SCALE] = 1.0
    shortest = staged(
        "min-swing (solve + re-sim)",
        fast_text,
        lambda: fast.solve(first, friction=1.2),
        args.repeats,
        "bar ≤ 1 s",
        iterations=lambda r: r.solution.iterations,
    )
    staged(
        f"min_swing() (normal + 3 starts, builds, {args.workers} processes)",
        fast_text,
        lambda: min_swing.min_swing(
            model, targets, settings, friction_Nm=1.2, starts=3, workers=args.workers
        ),
        1,
        "bar ≤ 5 s (whole command)",
        iterations=lambda r: (
            r.normal.solution.iterations
            + sum(s.solution.iterations for s in r.multistart.solutions)
        ),
    )

    moco_rows = []
    summary_file = DATA / "moco_summary.json"
    if summary_file.is_file() and not args.no_moco:
        sys.path.insert(0, str(REPO / "tests"))
        import test_moco_reference as reference_test

        summary = json.loads(summary_file.read_text())
        for name in ("effort", "min_time"):
            result, reduced = staged(
                f"Moco {name}: ours (build + solve)",
                f"N={reference_test.PROBLEM['settings']['mesh_intervals']}",
                lambda: reference_test.solve_ours(name),
                1,
                "bar ≥ 250× Moco",
                iterations=lambda pair: pair[0].solution.iterations,
            )
            ours = result.solution.solve_time_s + reduced.collocation.build_time_s
            moco = summary["problems"][name]
            moco_rows.append(
                (
                    name,
                    ours,
                    result.solution.solve_time_s,
                    moco["solver_duration_s"],
                    result.objective,
                    moco["objective"],
                    result.converged,
                )
            )

    print(
        f"\ntfswing optimal-control benchmark — {label}; {args.workers} process(es);"
        f" medians; NLP functions: {problem.functions_note}"
    )
    print(
        f"{'stage':52s} {'size':32s} {'wall [s]':>9s} {'CPU [s]':>8s} {'iter':>6s}"
        f" {'RSS [MB]':>9s}  bar"
    )
    for stage, size_, wall, cpu, count, memory, bar in ROWS:
        iterations = "" if count is None else str(count)
        print(
            f"{stage:52s} {size_:32s} {wall:9.3f} {cpu:8.3f} {iterations:>6s} {memory:9.1f}  {bar}"
        )
    feasible = sum(p.feasible for p in coarse.points)
    print(
        f"\noptimum: friction {optimum.friction_Nm:.3f} N·m, criterion {optimum.criterion:.5g}"
        f" ({optimum.solution.iterations} iterations from start 1's guess); coarse sweep"
        f" {feasible}/{len(coarse.points)} converged; band {len(band_points)} solves;"
        f" whole run: optimum {whole.optimum.friction_Nm:.3f} N·m, band"
        f" {whole.band_1pct_Nm[0]:.3f}–{whole.band_1pct_Nm[1]:.3f} N·m, largest feasible"
        f" {whole.max_feasible_friction_Nm:.3f} N·m; min swing {shortest.duration_s:.4f} s vs"
        f" measured {targets.duration_s:.4f} s"
    )
    for name, ours, solve_only, moco, objective, moco_objective, converged in moco_rows:
        print(
            f"Moco {name:9s}: ours {ours:6.2f} s (solve {solve_only:5.2f} s) vs Moco {moco:7.1f} s"
            f" → {moco / ours:5.1f}× (solve only {moco / solve_only:6.1f}×); objective"
            f" {objective:.6g} vs {moco_objective:.6g}"
            f" ({100 * (objective / moco_objective - 1):+.2f} %), converged {converged}"
        )
    print(
        f"max resident set size: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB"
        f" (bar ≤ 300 MB); load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
