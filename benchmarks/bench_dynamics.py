"""Cost of the compiled dynamics of :mod:`mrafsc.fast.dynamics` against Pinocchio.

For the UR5 of example-robot-data (6 joints) and its reduction to joints 1-3 (wrist locked),
all in one process, medians over ``--repeat`` repeats (``timeit.repeat``) of:

* ``pin.aba`` called from Python,
* ``CompiledDynamics.forward_dynamics`` called from Python (input validation included),
* each forward-dynamics kernel called ``--calls`` times inside an ``@numba.njit`` loop (the
  closed-loop use; the per-call cost is printed), with a preallocated work buffer (``*_ws``) and
  without (the kernel allocates it), and the RNEA / CRBA kernels for reference.

``forward_dynamics_ws`` is what the compiled closed loop calls
(fd3l for 3 joints, ``aba_ws`` otherwise; see the comment at ``FORWARD_DYNAMICS_METHOD``).

Then ``aba_ws`` against ``fd_crba_ws`` (and fd3l at 3 joints) on random serial
chains of 1 to 7 joints, which is how ``FORWARD_DYNAMICS_METHOD`` was chosen.

By default the timer is the thread's CPU clock (``time.thread_time``), which does not count time
the thread spends descheduled: on a shared machine wall-clock medians mostly measure the other
processes. ``--timer wall`` uses ``time.perf_counter``.

Run: ``python benchmarks/bench_dynamics.py [--repeat 31] [--calls 20000] [--timer thread|wall]``
"""

from __future__ import annotations

import argparse
import os
import site
import statistics
import sys
import time
import timeit

import numba
import numpy as np
import pinocchio as pin

from mrafsc.fast import dynamics as D

LOCKED = ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def find_ur5_urdf() -> str:
    rel = os.path.join("share", "example-robot-data", "robots", "ur_description", "urdf", "ur5_robot.urdf")
    for base in [*site.getsitepackages(), site.getusersitepackages(), sys.prefix]:
        for root in (os.path.join(base, "cmeel.prefix"), base):
            if os.path.exists(os.path.join(root, rel)):
                return os.path.join(root, rel)
    raise SystemExit("example-robot-data's ur5_robot.urdf was not found (pip install example-robot-data)")


def ur5_models() -> dict[str, pin.Model]:
    full = pin.buildModelFromUrdf(find_ur5_urdf())
    full.armature = np.full(full.nv, 0.05)
    q_lock = pin.neutral(full)
    reduced = pin.buildReducedModel(full, [full.getJointId(name) for name in LOCKED], q_lock)
    reduced.armature = np.full(reduced.nv, 0.05)
    return {"UR5 reduced (3 joints)": reduced, "UR5 (6 joints)": full}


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
def _loop_ws(kernel, R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out, work, calls):
    acc = 0.0
    for _ in range(calls):
        q[0] += 1e-12  # a different input every call, so nothing can be hoisted out of the loop
        kernel(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out, work)
        acc += out[0]
    return acc


@numba.njit
def _loop_plain(kernel, R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out, calls):
    acc = 0.0
    for _ in range(calls):
        q[0] += 1e-12
        kernel(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out)
        acc += out[0]
    return acc


@numba.njit
def _loop_crba(kernel, R, p, axis, mass, com, inertia, armature, gravity, q, out, work, calls):
    acc = 0.0
    for _ in range(calls):
        q[0] += 1e-12
        kernel(R, p, axis, mass, com, inertia, armature, gravity, q, out, work)
        acc += out[0, 0]
    return acc


class Bench:
    def __init__(self, repeat: int, calls: int, timer) -> None:
        self.repeat = repeat
        self.calls = calls
        self.timer = timer
        self.last_min = float("nan")

    def python(self, fn, number: int) -> float:
        """Median seconds per call of fn() from Python (the minimum goes to self.minima)."""
        fn()
        times = timeit.repeat(fn, number=number, repeat=self.repeat, timer=self.timer)
        self.last_min = min(times) / number
        return statistics.median(times) / number

    def njit(self, fn) -> float:
        """Median seconds per kernel call of fn(calls) (an njit loop of `calls` kernel calls)."""
        fn(10)
        times = timeit.repeat(lambda: fn(self.calls), number=1, repeat=self.repeat, timer=self.timer)
        self.last_min = min(times) / self.calls
        return statistics.median(times) / self.calls


def bench_model(bench: Bench, model: pin.Model) -> dict[str, tuple[float, float]]:
    """{row: (median, minimum)} seconds per call."""
    n = model.nq
    rng = np.random.default_rng(0)
    q, qd, tau = rng.uniform(-1.0, 1.0, (3, n))
    data = model.createData()
    dyn = D.CompiledDynamics(model)
    A = dyn.arrays
    out = np.empty(n)
    mat = np.empty((n, n))
    work = np.empty(D.work_shape(n))
    number = max(1, 4000 // n)
    res: dict[str, tuple[float, float]] = {}

    def py(row, fn):
        res[row] = (bench.python(fn, number), bench.last_min)

    def jit(row, fn):
        res[row] = (bench.njit(fn), bench.last_min)

    py("pin.aba (Python)", lambda: pin.aba(model, data, q, qd, tau))
    py("CompiledDynamics.forward_dynamics (Python)", lambda: dyn.forward_dynamics(q, qd, tau))
    py("pin.rnea (Python)", lambda: pin.rnea(model, data, q, qd, tau))
    py("pin.crba (Python)", lambda: pin.crba(model, data, q))
    for name in ("aba_ws", "fd_crba_ws", "forward_dynamics_ws", "rnea_ws"):  # the 3rd is fd3l at n = 3
        kernel = getattr(D, name)
        jit(f"{name} (njit loop)", lambda c, k=kernel: _loop_ws(k, *A, q, qd, tau, out, work, c))
    jit("crba_ws (njit loop)", lambda c: _loop_crba(D.crba_ws, *A, q, mat, work, c))
    for name in ("aba", "fd_crba", "rnea"):
        kernel = getattr(D, name)
        jit(f"{name} (njit loop, allocating)", lambda c, k=kernel: _loop_plain(k, *A, q, qd, tau, out, c))
    return res


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=31, help="timeit repeats; the median is shown")
    parser.add_argument("--calls", type=int, default=20000, help="kernel calls per njit-loop repeat")
    parser.add_argument("--timer", choices=("thread", "wall"), default="thread")
    parser.add_argument("--max-joints", type=int, default=7, help="random chains of 1..max-joints joints")
    args = parser.parse_args(argv)
    timer = time.thread_time if args.timer == "thread" else time.perf_counter
    bench = Bench(args.repeat, args.calls, timer)

    print(f"numba {numba.__version__}, Pinocchio {pin.__version__}, numpy {np.__version__}")
    print(f"timer: {args.timer}, median of {args.repeat} repeats; njit loops of {args.calls} calls")
    print(f"FORWARD_DYNAMICS_METHOD = {D.FORWARD_DYNAMICS_METHOD!r}\n")

    models = ur5_models()
    results = {label: bench_model(bench, model) for label, model in models.items()}
    labels = list(results)
    rows = list(dict.fromkeys(row for label in labels for row in results[label]))
    width = max(len(r) for r in rows)
    print(f"{'us per call: median (min)':<{width}}  " + "  ".join(f"{label:>22}" for label in labels))
    for row in rows:
        cells = [
            f"{results[label][row][0] * 1e6:.3f} ({results[label][row][1] * 1e6:.3f})"
            if row in results[label]
            else "-"
            for label in labels
        ]
        print(f"{row:<{width}}  " + "  ".join(f"{cell:>22}" for cell in cells))
    print()
    print("ratios of medians")
    ref = "pin.aba (Python)"
    for row in ("CompiledDynamics.forward_dynamics (Python)", "aba_ws (njit loop)", "fd_crba_ws (njit loop)"):
        print(
            f"{ref + ' / ' + row:<{width + 20}}  "
            + "  ".join(f"{results[label][ref][0] / results[label][row][0]:22.2f}" for label in labels)
        )
    for label in labels:
        r = {row: med for row, (med, _) in results[label].items()}
        print(
            f"  {label}: aba_ws / fd_crba_ws = {r['aba_ws (njit loop)'] / r['fd_crba_ws (njit loop)']:.3f}, "
            f"aba allocating / aba_ws = {r['aba (njit loop, allocating)'] / r['aba_ws (njit loop)']:.3f}"
        )

    print("\nrandom serial chains (RX/RY/RZ, random placements and inertias), median us per call, njit loop")
    print(f"{'joints':>6}  {'aba_ws':>8}  {'fd_crba_ws':>10}  {'aba/fd_crba':>11}")
    for n in range(1, args.max_joints + 1):
        model = random_chain(n, seed=100 + n)
        A = tuple(D.extract_chain(model))
        rng = np.random.default_rng(n)
        q, qd, tau = rng.uniform(-1.0, 1.0, (3, n))
        out = np.empty(n)
        work = np.empty(D.work_shape(n))
        t_aba = bench.njit(
            lambda c, A=A, q=q, qd=qd, tau=tau, out=out, w=work: _loop_ws(D.aba_ws, *A, q, qd, tau, out, w, c)
        )
        t_crba = bench.njit(
            lambda c, A=A, q=q, qd=qd, tau=tau, out=out, w=work: _loop_ws(
                D.fd_crba_ws, *A, q, qd, tau, out, w, c
            )
        )
        extra = ""
        if n == 3:
            fdws = D.forward_dynamics_ws  # fd3l at n = 3
            t_fd3l = bench.njit(
                lambda c, A=A, q=q, qd=qd, tau=tau, out=out, w=work, f=fdws: _loop_ws(f, *A, q, qd, tau, out, w, c)
            )
            extra = f"  fd3l {t_fd3l * 1e6:.3f} (aba/fd3l {t_aba / t_fd3l:.2f})"
        print(f"{n:6d}  {t_aba * 1e6:8.3f}  {t_crba * 1e6:10.3f}  {t_aba / t_crba:11.3f}{extra}")


if __name__ == "__main__":
    main()
