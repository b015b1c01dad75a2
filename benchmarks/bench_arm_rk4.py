"""The arm's RK4 with the forward dynamics inlined (``arm_rk4``) against the same RK4 calling the
compiled ``forward_dynamics`` (the structure before it was inlined), in one process.

Both integrate the recorded commands of a 12 s case-1 run (2,400 control periods of 5 RK4 steps:
48,000 forward-dynamics evaluations) from the run's initial state; the states must be
bit-identical. Medians and minima of this thread's CPU time over round-robin repeats; the ratio is
against the called form. The load average before and after is printed.

    python benchmarks/bench_arm_rk4.py [--repeat 41]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numba
import numpy as np

from mrafsc.config import load_scenario
from mrafsc.experiments.runner import CASES_DIR
from mrafsc.plants.actuators import drive_torque_into
from mrafsc.plants.arm import arm_rk4, rk4_finish, rk4_stage
from mrafsc.plants.dynamics import forward_dynamics, work_shape

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--repeat", type=int, default=41)
args = ap.parse_args()

sc = load_scenario(CASES_DIR / "case1.toml")
r = sc.run()
K = sc.plant.compiled_form()
U = np.ascontiguousarray(r.volts)
X0 = np.concatenate([r.q[0], r.qd[0]])


@numba.njit(inline="always", nogil=True, _nrt=False, error_model="numpy")
def derivatives_calling_fd(K, t, x, volts, tau_d, out, tau, work):
    n = volts.shape[0]
    drive_torque_into(volts, x, K.drive, tau)
    for i in range(n):
        tau[i] -= tau_d[i]
    if K.has_passive:
        for i in range(n):
            tau[i] -= K.passive[0, i] * x[n + i] + K.passive[1, i] * (x[i] - K.passive[2, i])
    ch = K.loaded if K.loaded_from <= t < K.loaded_until else K.bare
    forward_dynamics(ch, x[:n], x[n:], tau, out[n:], work)
    for i in range(n):
        out[i] = x[n + i]


@numba.njit(nogil=True, _nrt=False, error_model="numpy")
def rk4_calling_fd(K, t, h, substeps, x, volts, buf, work):
    n2 = x.shape[0]
    n = n2 // 2
    xs = buf[4]
    tau = buf[5, :n]
    zero = buf[6, :n]
    for r in range(n):
        zero[r] = 0.0
    for i in range(substeps):
        ti = t + i * h
        for stage in range(4):
            if stage == 0:
                ts = ti
                for r in range(n2):
                    xs[r] = x[r]
            else:
                ts = ti + h if stage == 3 else ti + 0.5 * h
                rk4_stage(x, buf, stage, h, xs)
            derivatives_calling_fd(K, ts, xs, volts, zero, buf[stage], tau, work)
        rk4_finish(x, buf, h, x)


def mk(f):
    @numba.njit(nogil=True, error_model="numpy")
    def run(K, U, X0, buf, work, out):
        x = X0.copy()
        for k in range(U.shape[0]):
            f(K, k * 0.005, 0.001, 5, x, U[k], buf, work)
            out[k] = x
        return x

    return run


runs = {"before: forward_dynamics called": mk(rk4_calling_fd), "after: inlined in arm_rk4": mk(arm_rk4)}
outs = {}
for k, f in runs.items():
    buf = np.empty((7, 6))
    work = np.empty(work_shape(3))
    out = np.empty((U.shape[0], 6))
    f(K, U, X0, buf, work, out)
    outs[k] = out
a, b = outs.values()
print("bit-identical states over 2,400 periods:", np.array_equal(a, b))
ts = {k: [] for k in runs}
load0 = os.getloadavg()
for _ in range(args.repeat):
    for k, f in runs.items():
        buf = np.empty((7, 6))
        work = np.empty(work_shape(3))
        out = np.empty((U.shape[0], 6))
        t0 = time.thread_time()
        f(K, U, X0, buf, work, out)
        ts[k].append(time.thread_time() - t0)
print("| row | median | min | ratio |\n|---|---:|---:|---:|")
base = statistics.median(ts[next(iter(ts))])
for k, v in ts.items():
    print(f"| {k} | {statistics.median(v) * 1e3:.2f} ms | {min(v) * 1e3:.2f} ms | {statistics.median(v) / base:.3f} |")
print(
    f"load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; {args.repeat} repeats"
)
