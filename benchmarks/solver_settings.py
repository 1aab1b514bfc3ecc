"""The measured table behind the default solver settings of the swing problems (issue 13).

    python benchmarks/solver_settings.py [--out FILE.json] [--problems a,b] [--variants x,y]

Problem set (code-built models of ``tests/data/moco_reference/reference_model.py``, targets
from each model's own forward simulation of the development excitation pattern, so every
problem is feasible):

- ``metabolic``: development model (pneumatic knee with chamber-pressure states, compliant
  tendons, first-order activation), minimum metabolic energy, friction fixed at 1.2 N·m;
- ``effort_b10_stop``: the reduced (Moco) model — friction-spring knee, compliant tendons,
  De Groote activation with smoothing b = 10, a hard extension stop (softplus width 1e-5 rad,
  i.e. max(); the template's is 2e-3 rad) — minimum ∫Σu² with Moco's boundary conditions
  (free initial muscle state, joint-angle terminal boxes, knee speed as a state bound);
- ``metabolic_b10_stop``: the same model, minimum metabolic energy;
- ``time_b10_stop``: the same model, minimum time (t_f free in [0.5, 1.5]·T).

Variants (each solved from the same guess, re-simulated):
``exact`` (exact Hessian, monotone μ, the 500-iteration cap, linear guess: the defaults
before), ``adaptive`` (μ strategy adaptive), ``limited-memory`` (L-BFGS Hessian, 3000
iterations), ``forward-guess`` (exact, from a forward simulation of measured-like
excitations: the pattern's amplitudes × 0.8), ``adaptive-forward`` (both), ``mesh50``,
``measured-path`` (the deterministic guess on the measured mean joint path instead of a
straight line), ``adaptive-measured`` (both).
Printed: objective (criterion), relative to the best of the row, IPOPT status, iterations,
solve CPU time, re-simulation verdict. The machine's load is printed with the table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _reference_model():
    """The development model, loaded by the tests' one loader (``tests/development_model.py``)."""
    sys.path.insert(0, str(REPO / "tests"))
    from development_model import reference

    return reference


def problems(reference):
    """name → (model, targets, settings, free_duration, pattern for the forward guess)."""
    from tfcli.ocp import swing

    development = reference.development_model()
    data = reference.spec("friction-spring", "de_groote")
    data["activation"]["smoothing"] = 10.0
    data["device"]["parameters"]["stop_smoothing_rad"] = 1e-5
    reduced = reference.model_from_spec(data)
    moco_like = dict(
        initial_muscle_state="free",
        knee_velocity_bound="state",
        terminal_constraints="joints",
        base_time_scaling="absolute",
        early_extension_margin_deg=0.0,
    )
    base = swing.SwingSettings(mesh_intervals=30)
    return {
        "metabolic": (development, reference.simulated_targets(development), base, False),
        "effort_b10_stop": (
            reduced,
            reference.simulated_targets(reduced),
            replace(base, objective=swing.EFFORT, regularization_weight=0.0, **moco_like),
            False,
        ),
        "metabolic_b10_stop": (
            reduced,
            reference.simulated_targets(reduced),
            replace(base, **moco_like),
            False,
        ),
        "time_b10_stop": (
            reduced,
            reference.simulated_targets(reduced),
            replace(base, **moco_like),
            True,
        ),
    }


VARIANTS = {  # name → (SwingSettings changes, guess)
    "exact": ({}, "linear"),
    "adaptive": ({"mu_strategy": "adaptive"}, "linear"),
    "limited-memory": (
        {"hessian_approximation": "limited-memory", "max_iterations": 3000},
        "linear",
    ),
    "forward-guess": ({}, "forward"),
    "adaptive-forward": ({"mu_strategy": "adaptive"}, "forward"),
    "mesh50": ({"mesh_intervals": 50}, "linear"),
    "measured-path": ({"guess_path": "measured"}, "linear"),
    "adaptive-measured": ({"mu_strategy": "adaptive", "guess_path": "measured"}, "linear"),
}


def forward_guess(reference, model, friction):
    """Forward simulation of measured-like excitations (the pattern's amplitudes × 0.8)."""
    from tfcli.ocp import collocation as col

    pattern = list(reference.DEVELOPMENT_PATTERN)
    for i in (0, 2, 4):
        pattern[i] *= 0.8
    time_s, states = reference.simulated_swing(model, tuple(pattern), friction)
    controls = np.array([reference.pattern_excitation(t, tuple(pattern)) for t in time_s])
    return col.TrajectoryGuess(time=time_s, states=states, controls=controls)


def solve(reference, name, variant):
    from tfcli.ocp import swing

    model, targets, settings, free = problems(reference)[name]
    changes, guess_kind = VARIANTS[variant]
    settings = replace(settings, **changes)
    friction = reference.FRICTION_NM
    problem = swing.SwingProblem(
        model, targets, settings, friction_range=(friction, friction), free_duration=free
    )
    guess = forward_guess(reference, model, friction) if guess_kind == "forward" else None
    if guess is not None and free:
        guess.final_time = float(guess.time[-1])
    cpu = time.process_time()
    result = problem.solve(guess, friction=friction, label=f"{name}/{variant}")
    cpu = time.process_time() - cpu
    return {
        "problem": name,
        "variant": variant,
        "criterion": result.criterion,
        "objective": result.objective,
        "status": result.solution.return_status,
        "iterations": result.solution.iterations,
        "cpu_s": cpu,
        "converged": result.converged,
        "resimulation": None if result.resimulation is None else result.resimulation.message,
        "functions": problem.functions_note.split(" (")[0],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None)
    parser.add_argument("--problems", default=None)
    parser.add_argument("--variants", default=None)
    args = parser.parse_args(argv)
    reference = _reference_model()
    names = args.problems.split(",") if args.problems else list(problems(reference))
    variants = args.variants.split(",") if args.variants else list(VARIANTS)
    rows = []
    print(f"load {os.getloadavg()[0]:.1f} (1-min average) on {os.cpu_count()} cores", flush=True)
    for name in names:
        for variant in variants:
            row = solve(reference, name, variant)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"load {os.getloadavg()[0]:.1f} at the end")
    print(
        "\n| problem | variant | criterion | vs best | status | iterations | CPU [s] | converged |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        group = [r for r in rows if r["problem"] == name]
        good = [r["criterion"] for r in group if r["converged"]]
        best = min(good) if good else float("nan")
        for r in group:
            relative = r["criterion"] / best - 1 if r["converged"] else float("nan")
            print(
                f"| {name} | {r['variant']} | {r['criterion']:.6g} | {relative:+.2%} |"
                f" {r['status']} | {r['iterations']} | {r['cpu_s']:.1f} |"
                f" {'yes' if r['converged'] else 'no'} |"
            )
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    raise SystemExit(main())
