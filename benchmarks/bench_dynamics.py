"""The compiled articulated-body algorithm (:func:`mrafsc.plants.dynamics.aba_ws`) against Pinocchio's.

For the rigid bodies of the shipped arms (PUMA 560 joints 1-3 of case 1, the UR5 with 3 and
with 6 joints) and for random serial chains of 1 to ``--max-joints`` revolute joints, in one
process, medians (and minima) over ``--repeat`` repeats of:

* ``pinocchio.aba`` called from Python;
* ``aba_ws`` called from Python (the numba dispatch of a :class:`~mrafsc.plants.dynamics.ChainData`
  of 8 arrays and 5 more arrays included);
* ``aba_ws`` called ``--calls`` times inside a compiled loop (how the compiled engine calls it),
  a different state every call;

and the largest difference of the accelerations from Pinocchio's over those states.

    python benchmarks/bench_dynamics.py [--repeat 15] [--calls 20000] [--timer thread|wall]

By default the timer is the thread's CPU clock (``time.thread_time``), which does not count the
time the thread waits for a core on a shared machine; ``--timer wall`` uses ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin

import mrafsc
from mrafsc.config import load_scenario
from mrafsc.plants.dynamics import aba_ws, extract_chain, work_shape

CASES = Path(mrafsc.__file__).parent / "experiments" / "cases"


def shipped_models() -> dict[str, pin.Model]:
    return {
        "PUMA 560, 3 joints (case 1)": load_scenario(CASES / "case1.toml").plant.rigid_body.model,
        "UR5, 3 joints (ur5_3dof)": load_scenario(CASES / "ur5_3dof.toml").plant.rigid_body.model,
        "UR5, 6 joints (ur5_6dof)": load_scenario(CASES / "ur5_6dof.toml").plant.rigid_body.model,
    }


def random_chain(n: int, seed: int) -> pin.Model:
    rng = np.random.default_rng(seed)
    pin.seed(seed)
    model = pin.Model()
    kinds = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ]
    parent = 0
    for i in range(n):
        parent = model.addJoint(parent, kinds[rng.integers(3)](), pin.SE3.Random(), f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.armature = np.full(n, 0.05)
    return model


@numba.njit
def _aba_loop(chain, Q, QD, TAU, out, calls):  # pragma: no cover - compiled
    """``calls`` calls of aba_ws, cycling through the rows of the states."""
    work = np.empty(work_shape(Q.shape[1]))
    rows = Q.shape[0]
    for c in range(calls):
        k = c % rows
        aba_ws(chain, Q[k], QD[k], TAU[k], out[k], work)


def bench_model(model: pin.Model, *, repeat: int, calls: int, timer) -> dict[str, float]:
    """{row: seconds per call} (median and min) and the largest |qdd - qdd_pinocchio|."""
    n = model.nv
    rng = np.random.default_rng(0)
    rows = 256
    Q, QD, TAU = (np.ascontiguousarray(rng.uniform(-1.0, 1.0, (rows, n))) for _ in range(3))
    chain = extract_chain(model)
    data = model.createData()
    out = np.empty((rows, n))
    work = np.empty(work_shape(n))
    q, qd, tau, one = Q[0], QD[0], TAU[0], np.empty(n)
    number = max(1, 4000 // n)
    _aba_loop(chain, Q, QD, TAU, out, rows)  # compile (once per chain type)
    funcs = {
        "pinocchio.aba, from Python": (lambda: pin.aba(model, data, q, qd, tau), number),
        "aba_ws, from Python": (lambda: aba_ws(chain, q, qd, tau, one, work), number),
        "aba_ws in a compiled loop": (lambda: _aba_loop(chain, Q, QD, TAU, out, calls), calls),
    }
    times: dict[str, list[float]] = {k: [] for k in funcs}
    for f, _ in funcs.values():
        f()
    for _ in range(repeat):  # round-robin
        for k, (f, num) in funcs.items():
            times[k].append(timeit.timeit(f, number=1 if num == calls else num, timer=timer) / num)
    res = {k: statistics.median(v) for k, v in times.items()}
    res.update({f"{k} (min)": min(v) for k, v in times.items()})
    _aba_loop(chain, Q, QD, TAU, out, rows)
    ref = np.array([pin.aba(model, data, Q[k], QD[k], TAU[k]) for k in range(rows)])
    res["max_abs_dqdd"] = float(np.max(np.abs(out - ref)))
    return res


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=15, help="repeats; the median is shown")
    ap.add_argument("--calls", type=int, default=20000, help="aba_ws calls per compiled-loop repeat")
    ap.add_argument("--timer", choices=("thread", "wall"), default="thread")
    ap.add_argument("--max-joints", type=int, default=7, help="random chains of 1..max-joints joints")
    args = ap.parse_args(argv)
    timer = time.thread_time if args.timer == "thread" else time.perf_counter
    print(
        f"numba {numba.__version__}, Pinocchio {pin.__version__}, NumPy {np.__version__}; timer {args.timer}, "
        f"median (min) of {args.repeat} repeats, compiled loops of {args.calls} calls\n"
    )
    models = shipped_models()
    models.update({f"random chain, {n} joints": random_chain(n, seed=100 + n) for n in range(1, args.max_joints + 1)})
    print(
        "| model | pinocchio.aba from Python (us) | aba_ws from Python (us) | aba_ws in a compiled loop (us) "
        "| pinocchio.aba / aba_ws in loop | max abs dqdd (rad/s^2) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for label, model in models.items():
        r = bench_model(model, repeat=args.repeat, calls=args.calls, timer=timer)

        def cell(k: str, r=r) -> str:
            return f"{r[k] * 1e6:.3g} ({r[k + ' (min)'] * 1e6:.3g})"

        ratio = r["pinocchio.aba, from Python"] / r["aba_ws in a compiled loop"]
        print(
            f"| {label} | {cell('pinocchio.aba, from Python')} | {cell('aba_ws, from Python')} | "
            f"{cell('aba_ws in a compiled loop')} | {ratio:.2f} | {r['max_abs_dqdd']:.2g} |"
        )


if __name__ == "__main__":
    main()
