"""Step cost of the MRAFSC against the number of joints: the MIMO rule base grows as L**n.

One control step (:func:`mrafsc.controllers.mrafsc.mrafsc_step`: reference model, error and
sliding variable, fuzzy basis, adaptive law, output) is timed for the MIMO form with 3**n rules
(n = 1..7: 3 to 2187 rules) and for the SISO-based form (3 rules per joint), two ways:
:meth:`MRAFSC.step` called from Python (input checks and the dispatch to the compiled kernel
included), and the kernel called ``--number`` times in a row inside a compiled loop (what the
compiled engine pays per control period). The input is tracking-like (the measured angle is the
reference plus a small random error, so the sliding variables move through the grid as in
closed loop). The table gives the median (and the minimum) over ``--repeats`` repeats of
``--number`` steps, timed round-robin over the configurations, and the share of the control
period at 200 Hz (the paper's PC) and 1 kHz of the Python-called step's median.

    python benchmarks/bench_rule_growth.py             # Markdown table
    python benchmarks/bench_rule_growth.py --json out.json

Not a test: timings depend on the machine. Run it on an idle one.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import timeit

import numba
import numpy as np

from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.mrafsc import MRAFSC, MRAFSCParams, mrafsc_step
from mrafsc.io import atomic_write_json

PERIODS = {"200 Hz": 5e-3, "1 kHz": 1e-3}


@numba.njit
def _step_loop(P, S, Q, RQ, RQD, i0, number):  # pragma: no cover - compiled
    """``number`` steps on the rows i0, i0 + 1, ... (cyclically) of the inputs."""
    steps = Q.shape[0]
    for k in range(number):
        i = (i0 + k) % steps
        mrafsc_step(P, S, Q[i], RQ[i], RQD[i])
    return S.u[0]


def make_steppers(n: int, form: str, *, steps: int, number: int, dt: float = 5e-3, seed: int = 0):
    """One MRAFSC step from Python, ``number`` steps in a compiled loop, and the controller."""
    ctrl = MRAFSC(MRAFSCParams(n_joints=n, form=form), dt=dt)
    ctrl.reset(q0=np.zeros(n))
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * dt
    qd = np.ascontiguousarray(0.5 * np.sin(2.0 * t)[:, None] * np.ones(n))
    zero = np.zeros((steps, n))
    refs = [ReferenceSample(q=qd[i], qd=zero[i], qdd=zero[i]) for i in range(steps)]
    meas = np.ascontiguousarray(qd + 0.02 * rng.standard_normal((steps, n)))
    state = {"i": 0}

    def one() -> None:
        i = state["i"] % steps
        ctrl.step(t[i], meas[i], refs[i])
        state["i"] += 1

    def block() -> None:
        _step_loop(ctrl.kernel_params, ctrl.kernel_state, meas, qd, zero, state["i"] % steps, number)
        state["i"] += number

    return one, block, ctrl


def measure(configs: list[tuple[str, int]], *, number: int, repeats: int) -> list[dict]:
    """Median and minimum time per step (s) of each (form, n), both ways, timed round-robin.

    Every repeat times ``number`` steps of each configuration in turn, so a change of machine
    load during the run affects all of them alike.
    """
    steppers = []
    for form, n in configs:
        one, block, ctrl = make_steppers(n, form, steps=2000, number=number)
        for _ in range(200):  # warm-up: first-step set-up, caches
            one()
        block()  # compiles the loop for this configuration's types
        steppers.append((form, n, ctrl.n_rules, one, block))
    py: list[list[float]] = [[] for _ in steppers]
    jit: list[list[float]] = [[] for _ in steppers]
    for _ in range(repeats):
        for k, (_, _, _, one, block) in enumerate(steppers):
            py[k].append(timeit.timeit(one, number=number) / number)
            jit[k].append(timeit.timeit(block, number=1) / number)
    return [
        {
            "form": f,
            "n": n,
            "rules": m,
            "median_s": statistics.median(p),
            "min_s": min(p),
            "loop_median_s": statistics.median(j),
            "loop_min_s": min(j),
        }
        for (f, n, m, _, _), p, j in zip(steppers, py, jit, strict=True)
    ]


def table(rows: list[dict]) -> str:
    head = (
        "| form | n | rules per rule base | from Python: median (us) | min (us) | "
        "compiled loop: median (us) | min (us) | " + " | ".join(f"from Python / {k} period" for k in PERIODS) + " |"
    )
    sep = "|---|---:|---:|---:|---:|---:|---:|" + "---:|" * len(PERIODS)
    lines = [head, sep]
    for r in rows:
        shares = " | ".join(f"{100 * r['median_s'] / p:.2f} %" for p in PERIODS.values())
        us = (
            f"{1e6 * r['median_s']:.2f} | {1e6 * r['min_s']:.2f} | "
            f"{1e6 * r['loop_median_s']:.3g} | {1e6 * r['loop_min_s']:.3g}"
        )
        lines.append(f"| {r['form']} | {r['n']} | {r['rules']} | {us} | {shares} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-joints", type=int, default=7)
    ap.add_argument("--number", type=int, default=200, help="steps per repeat")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--json", help="also write the rows to this JSON file (atomically)")
    args = ap.parse_args(argv)
    configs = [(form, n) for form in ("mimo", "siso") for n in range(1, args.max_joints + 1)]
    rows = measure(configs, number=args.number, repeats=args.repeats)
    print(
        f"Python {platform.python_version()}, NumPy {np.__version__}, numba {numba.__version__}, "
        f"{platform.machine()}, {platform.processor() or platform.system()}; "
        f"median of {args.repeats} x {args.number} steps\n"
    )
    print(table(rows))
    if args.json:
        atomic_write_json(args.json, {"platform": platform.platform(), "python": sys.version, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
