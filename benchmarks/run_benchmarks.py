"""Benchmarks of mrafsc's closed loop on the compiled and the Python engine, its kernels and anchors.

One process, medians over repeats (``timeit``), printed as a table with a ratio to each group's
reference row (marked ``*``); the rows of a group are timed round-robin (every repeat runs each
row once, in turn), so that a change of machine load hits them alike.

machine calibration (first and last)
    a dependent multiply-add chain and libm ``exp`` in numba loops: a shared machine's speed
    varies with its neighbours, so compare rows of one run, or scale by these.
closed loop, 12 s case 1 (200 Hz, 5 RK4 steps of 1 ms per period, PUMA 560 joints 1-3, 4000-count encoder)
    ``simulate(engine="compiled")``: its ``wall_time_s`` (the loop alone, *) and the whole call;
    ``simulate(engine="python")``: its ``wall_time_s`` and the whole call; the Python loop on a
    Robotics Toolbox plant (``accel`` as the plant; one run, ``--quick`` a 1.2 s run x 10).
closed loop, 12 s UR5 6 joints (``ur5_6dof.toml``)
    the compiled loop's ``wall_time_s`` with the MIMO MRAFSC (729 rules, *) and with the
    SISO-based variant (3 rules per joint).
control step (case 1: MIMO, 27 rules, adaptive law included), per step
    ``MRAFSC.step`` called from Python and the compiled ``mrafsc_step`` in a compiled loop (*),
    both fed the measured angles and references of a 12 s case-1 run (2400 steps; the
    controller is reset before every repeat, outside the timing). Anchors, one inference of a
    comparable 27-rule, 3-input Gaussian system without adaptation: plain NumPy (rule strengths,
    normalization, theta^T w), simpful (zero-order Sugeno, product AND) and scikit-fuzzy's
    control API (Mamdani, centroid).
plant (PUMA 560 joints 1-3, wrist locked), per forward-dynamics evaluation
    ``Arm.derivatives`` (drives + compiled ABA) and ``pinocchio.aba`` called from Python;
    Robotics Toolbox ``accel`` (6-joint DH model, wrist at 0) from Python; ``aba_ws`` in a
    compiled loop (*); one RK4 stage (``arm_rk4`` over 5 steps per call, / 20), in a compiled
    loop; all on the states, commands and torques of a 12 s case-1 run.
first use, a 0.5 s case-1 run in a new process (``MRAFSC_CACHE_DIR`` a fresh folder)
    cold (every kernel compiled), warm (* the same command again: kernels from the disk cache),
    and the import alone.
commands as a user runs them (whole process)
    ``mrafsc run case1 --out DIR`` (warm cache, *); with ``--reproduce`` also
    ``mrafsc reproduce --quick --out DIR``.
sweep (only with ``--sweep-runs N``)
    the shipped example sweep cut to N runs: serially in this process (*) and on a Dask
    LocalCluster of 2 processes, per run, with runs/s and the extrapolation to 10,000 runs.

Then the agreement of the engines (max |q_compiled - q_python| over 12 s with an ideal encoder
and with the encoder, case 1 and the UR5 MIMO) and a split of the compiled loop's time.

    python benchmarks/run_benchmarks.py                  # full
    python benchmarks/run_benchmarks.py --quick          # fewer repeats, 1.2 s Robotics Toolbox loop x 10
    python benchmarks/run_benchmarks.py --reproduce      # also time `mrafsc reproduce --quick`
    python benchmarks/run_benchmarks.py --sweep-runs 400 # also the example sweep, serial and 2 workers
    python benchmarks/run_benchmarks.py --json out.json  # also write the results (atomically)
    python benchmarks/run_benchmarks.py --timer thread   # this thread's CPU time for the rows timed here

Not a test: timings depend on the machine and its load; the load average is printed and stored.
On a loaded machine the wall clock also counts the time the process waits for a core, the more
the longer a call; ``--timer thread`` times the rows timed by ``timeit`` with this thread's CPU
time instead (``wall_time_s`` is the engine's own wall clock, and processes are timed by the wall
clock, whatever the timer).
Compilation is never timed except in the first-use group (the kernels compile on first use and
are cached on disk; the benchmark's own loops are compiled when the process starts).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pinocchio as pin

import mrafsc
from mrafsc._jit import cache_dir
from mrafsc.config import load_scenario
from mrafsc.controllers.mrafsc import mrafsc_step
from mrafsc.fuzzy import RuleGrid
from mrafsc.io import atomic_write_json
from mrafsc.plants.actuators import _net_drive_torque
from mrafsc.plants.arm import arm_rk4
from mrafsc.plants.dynamics import aba_ws, forward_dynamics, work_shape
from mrafsc.simulation import simulate

CASES = Path(mrafsc.__file__).parent / "experiments" / "cases"
CASE1 = CASES / "case1.toml"
UR5 = CASES / "ur5_6dof.toml"
IDEAL = {"sensor": {"enabled": False}}  # no encoder: the controller sees the true angle
TIMER = [time.perf_counter]  # --timer thread: time.thread_time (CPU time of this thread)


# ------------------------------------------------------------------------------ helpers
class Table:
    """Collected rows: group, label, median and min time per call (s), repeats, reference flag."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def add(
        self, group: str, label: str, times: list[float], per: int = 1, *, ref: bool = False, note: str = ""
    ) -> dict[str, Any]:
        row = {
            "group": group,
            "label": label,
            "median_s": statistics.median(times) / per,
            "min_s": min(times) / per,
            "repeats": len(times),
            "calls_per_repeat": per,
            "reference": ref,
            "note": note,
        }
        self.rows.append(row)
        return row

    def render(self) -> str:
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in self.rows:
            groups.setdefault(r["group"], []).append(r)
        out = ["| group | what | median | min | ratio (median / *) | repeats |", "|---|---|---:|---:|---:|---:|"]
        for g, rows in groups.items():
            ref = next((r for r in rows if r["reference"]), rows[0])
            for r in rows:
                r["ratio"] = r["median_s"] / ref["median_s"]
                mark = " *" if r is ref else ""
                label = r["label"] + mark + (f" ({r['note']})" if r["note"] else "")
                out.append(
                    f"| {g} | {label} | {_fmt(r['median_s'])} | {_fmt(r['min_s'])} | "
                    f"{r['ratio']:.3g} | {r['repeats']} |"
                )
        return "\n".join(out)

    def median(self, group: str, label_start: str) -> float:
        return next(r["median_s"] for r in self.rows if r["group"] == group and r["label"].startswith(label_start))


def _fmt(s: float) -> str:
    a = abs(s)
    if a >= 1.0:
        return f"{s:.2f} s"
    if a >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    if a >= 1e-6:
        return f"{s * 1e6:.3g} us"
    return f"{s * 1e9:.3g} ns"


def round_robin(
    funcs: dict[str, Callable[[], Any]],
    repeats: int,
    number: int = 1,
    *,
    setup: dict[str, Callable[[], Any]] | None = None,
    warm: bool = True,
) -> dict[str, list[float]]:
    """``timeit`` each callable ``number`` times per repeat, the callables in turn every repeat.

    ``setup[k]`` (optional) runs before each repeat of ``k``, outside the timing.
    """
    setup = setup or {}
    timers = {k: timeit.Timer(f, setup=setup.get(k, "pass"), timer=TIMER[0]) for k, f in funcs.items()}
    if warm:
        with contextlib.redirect_stdout(io.StringIO()):  # warm up (and compile); simpful prints a banner
            for k, f in funcs.items():
                setup.get(k, lambda: None)()
                f()
    out: dict[str, list[float]] = {k: [] for k in funcs}
    for _ in range(repeats):
        for k, tm in timers.items():
            out[k].append(tm.timeit(number=number))
    return out


def case1(duration: float = 12.0, **sections: dict):
    over = {"simulation": {"duration": duration, "transient": min(2.0, duration / 2)}, **sections}
    return load_scenario(CASE1, overrides=over)


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def ur5(variant: str = "mimo", **sections: dict):
    """The UR5 6-joint case with one of its ``[variants]`` (``mimo`` or ``siso``) applied."""
    with UR5.open("rb") as fh:
        over = {k: v for k, v in tomllib.load(fh)["variants"][variant].items() if k != "label"}
    return load_scenario(UR5, overrides=_merge(over, sections))


def run(sc, engine: str):
    return simulate(
        sc.plant, sc.controller, sc.trajectory, sc.simulation, encoder=sc.encoder, faults=sc.faults, engine=engine
    )


# ------------------------------------------------------------------------------ compiled loops
# Not cached on disk: they call (and so depend on) mrafsc's kernels, whose cache is keyed by
# mrafsc's sources; compiling these few loops takes a few seconds at start-up.
@numba.njit
def _step_loop(P, S, Q, RQ, RQD, U):  # pragma: no cover - compiled
    """``mrafsc_step`` on every row of the recorded inputs; the commands into U."""
    for k in range(Q.shape[0]):
        mrafsc_step(P, S, Q[k], RQ[k], RQD[k])
        for i in range(U.shape[1]):
            U[k, i] = S.u[i]


@numba.njit
def _aba_loop(chain, Q, QD, TAU, out):  # pragma: no cover - compiled
    work = np.empty(work_shape(Q.shape[1]))
    for k in range(Q.shape[0]):
        aba_ws(chain, Q[k], QD[k], TAU[k], out[k], work)


@numba.njit
def _fd_loop(chain, Q, QD, TAU, out):  # pragma: no cover - compiled
    work = np.empty(work_shape(Q.shape[1]))
    for k in range(Q.shape[0]):
        forward_dynamics(chain, Q[k], QD[k], TAU[k], out[k], work)


@numba.njit
def _rk4_loop(K, X, V, h, sub, out):  # pragma: no cover - compiled
    """``sub`` RK4 steps of h from every recorded state with its command held."""
    n = V.shape[1]
    buf = np.empty((7, 2 * n))
    work = np.empty(work_shape(n))
    x = np.empty(2 * n)
    for k in range(X.shape[0]):
        for r in range(2 * n):
            x[r] = X[k, r]
        arm_rk4(K, 0.0, h, sub, x, V[k], buf, work)
        for r in range(2 * n):
            out[k, r] = x[r]


@numba.njit
def _calib_fma(n):  # pragma: no cover - compiled
    acc = 0.0
    for k in range(n):
        acc = acc * 0.999999 + 1e-9 * k
    return acc


@numba.njit
def _calib_exp(x, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = np.exp(x[k])


# ------------------------------------------------------------------------------ groups
def bench_calibration(tab: Table, quick: bool, when: str) -> None:
    """Two fixed workloads that show how fast this machine is right now (it varies on shared VMs)."""
    g = "machine calibration"
    n = 200_000
    x = -np.linspace(0.0, 12.0, n)
    out = np.empty(n)
    t = round_robin({"fma": lambda: _calib_fma(n), "exp": lambda: _calib_exp(x, out)}, 5 if quick else 15)
    tab.add(g, f"dependent multiply-add (numba loop), per iteration, {when}", t["fma"], n, ref=when == "start")
    tab.add(g, f"libm exp (numba loop), per call, {when}", t["exp"], n)


class RTBPuma3:
    """PUMA 560 joints 1-3 on Robotics Toolbox for the Python engine: ``accel`` is the plant.

    ``rtb.models.DH.Puma560().nofriction()`` with the wrist at q = qd = 0 and zero wrist torque;
    joints 1-3 get the mrafsc drives' torque (saturation, gear friction), and only their
    accelerations are integrated (RTB has no locked-joint model, so the wrist's reaction on
    joints 1-3 is not that of mrafsc's locked wrist: a timing anchor, not a reference).
    """

    def __init__(self, arm: Any) -> None:
        import roboticstoolbox as rtb

        self.robot = rtb.models.DH.Puma560().nofriction()
        self.n_joints = 3
        self.joint_names = tuple(arm.joint_names)
        self._P = arm.drives._kernel_params
        self.voltage_limit = arm.voltage_limit
        self.q_lower, self.q_upper = arm.q_lower, arm.q_upper
        self._z3 = np.zeros(3)

    def derivatives(self, t: float, x: np.ndarray, volts: np.ndarray) -> np.ndarray:
        tau = _net_drive_torque(volts, x, self._P)
        q6 = np.concatenate((x[:3], self._z3))
        qd6 = np.concatenate((x[3:], self._z3))
        qdd = self.robot.accel(q6, qd6, np.concatenate((tau, self._z3)))
        return np.concatenate((x[3:], np.asarray(qdd).reshape(-1)[:3]))

    def joint_torque(self, t: float, x: np.ndarray, volts: np.ndarray) -> np.ndarray:
        return _net_drive_torque(np.asarray(volts, float), np.asarray(x, float), self._P)

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.robot.fkine(np.concatenate((q, self._z3))).t)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.robot.inertia(np.concatenate((q, self._z3))))[:3, :3]


def bench_loop_case1(tab: Table, quick: bool) -> dict[str, Any]:
    g = "closed loop, 12 s case 1"
    sc = case1()
    last: dict[str, Any] = {}

    def compiled() -> None:
        last["compiled"] = r = run(sc, "compiled")
        inner["compiled"].append(r.wall_time_s)

    def python() -> None:
        last["python"] = r = run(sc, "python")
        inner["python"].append(r.wall_time_s)

    inner: dict[str, list[float]] = {"compiled": [], "python": []}
    reps = 5 if quick else 15
    t = round_robin({"compiled": compiled, "python": python}, reps)
    inner = {k: v[-reps:] for k, v in inner.items()}  # drop the warm-up call
    tab.add(g, 'simulate(engine="compiled"), wall_time_s (the loop)', inner["compiled"], ref=True)
    tab.add(g, 'simulate(engine="compiled"), whole call', t["compiled"])
    tab.add(g, 'simulate(engine="python"), wall_time_s (the loop)', inner["python"])
    tab.add(g, 'simulate(engine="python"), whole call', t["python"])
    assert last["compiled"].meta["engine"] == "compiled" and last["python"].meta["engine"] == "python"

    # The Python engine on a Robotics Toolbox plant (accel as the plant): it takes seconds.
    dur = 1.2 if quick else 12.0
    sc_r = case1(dur)
    rtb_plant = RTBPuma3(sc_r.plant)
    rtb_res = simulate(
        rtb_plant, sc_r.controller, sc_r.trajectory, sc_r.simulation, encoder=sc_r.encoder, engine="python"
    )
    tab.add(
        g,
        'simulate(engine="python") on Robotics Toolbox accel, wall_time_s',
        [rtb_res.wall_time_s * 12.0 / dur],
        note="1.2 s run x 10" if quick else "one run",
    )
    return {
        "compiled": last["compiled"],
        "python": last["python"],
        "rms_error_deg_rtb_plant": rtb_res.rms_error_deg().tolist(),
        "rtb_loop_duration_s": dur,
    }


def bench_loop_ur5(tab: Table, quick: bool) -> dict[str, Any]:
    g = "closed loop, 12 s UR5 6 joints"
    scs = {"mimo": ur5("mimo"), "siso": ur5("siso")}
    last: dict[str, Any] = {}
    inner: dict[str, list[float]] = {k: [] for k in scs}

    def one(k: str) -> Callable[[], None]:
        def f() -> None:
            last[k] = r = run(scs[k], "compiled")
            inner[k].append(r.wall_time_s)

        return f

    reps = 5 if quick else 15
    t = round_robin({k: one(k) for k in scs}, reps)
    inner = {k: v[-reps:] for k, v in inner.items()}
    tab.add(g, f"MIMO, {scs['mimo'].controller.n_rules} rules, compiled, wall_time_s", inner["mimo"], ref=True)
    tab.add(g, "MIMO, compiled, whole call", t["mimo"])
    tab.add(g, f"SISO-based, {scs['siso'].controller.n_rules} rules per joint, compiled, wall_time_s", inner["siso"])
    tab.add(g, "SISO-based, compiled, whole call", t["siso"])
    return {"mimo": last["mimo"], "siso": last["siso"]}


def agreement(loop1: dict[str, Any], loop6: dict[str, Any]) -> list[dict[str, Any]]:
    """max |q_compiled - q_python| (and |u|, RMS error) over 12 s, ideal encoder and with the encoder."""
    rows = []

    def add(name: str, enc: str, a, b) -> None:
        rows.append(
            {
                "case": name,
                "encoder": enc,
                "max_abs_dq_rad": float(np.max(np.abs(a.q - b.q))),
                "max_abs_du_V": float(np.max(np.abs(a.volts - b.volts))),
                "max_abs_drms_deg": float(np.max(np.abs(a.rms_error_deg() - b.rms_error_deg()))),
                "python_wall_time_s": float(b.wall_time_s),
            }
        )

    for name, make in (("case 1", lambda **s: case1(**s)), ("UR5 6 joints, MIMO", lambda **s: ur5("mimo", **s))):
        sc = make(**IDEAL)
        add(name, "ideal", run(sc, "compiled"), run(sc, "python"))
    add("case 1", "4000 counts", loop1["compiled"], loop1["python"])
    sc = ur5("mimo")
    add("UR5 6 joints, MIMO", "4000 counts", loop6["mimo"], run(sc, "python"))
    return rows


# fuzzy anchors ---------------------------------------------------------------------------------
def _label_grid():
    grid = RuleGrid(3, (-1.0, 0.0, 1.0), 1.0)
    rng = np.random.default_rng(0)
    theta = rng.uniform(-2.0, 2.0, size=(27, 3))
    return grid, theta


def skfuzzy_system(grid: RuleGrid):
    """27 rules over three inputs N/Z/P (Gaussian, the MRAFSC's width), five output labels."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    univ = np.linspace(-1.0, 1.0, 101)
    sig = 1.0 / np.sqrt(2.0)  # exp(-(x - c)^2 / sigma_mrafsc^2) with sigma_mrafsc = 1
    ins = []
    for i in range(3):
        a = ctrl.Antecedent(univ, f"s{i}")
        for name, c in zip(("N", "Z", "P"), (-1.0, 0.0, 1.0), strict=True):
            a[name] = fuzz.gaussmf(univ, c, sig)
        ins.append(a)
    out = ctrl.Consequent(np.linspace(-2.0, 2.0, 101), "u")
    out_names = ("NB", "NS", "ZE", "PS", "PB")
    for name, c in zip(out_names, (-2.0, -1.0, 0.0, 1.0, 2.0), strict=True):
        out[name] = fuzz.gaussmf(out.universe, c, 0.5)
    rules = []
    labels = ("N", "Z", "P")
    for k in range(grid.n_rules):
        idx = [int(round(c)) + 1 for c in grid.centers[k]]  # 0, 1, 2
        level = int(np.clip(round((sum(idx) - 3) * 2 / 3), -2, 2))
        ante = ins[0][labels[idx[0]]] & ins[1][labels[idx[1]]] & ins[2][labels[idx[2]]]
        rules.append(ctrl.Rule(ante, out[out_names[level + 2]]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def simpful_system(grid: RuleGrid, theta: np.ndarray):
    """The same 27 rules as a zero-order Sugeno system (rule k outputs theta[k, 0]), product AND."""
    import simpful as sf

    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    sig = 1.0 / np.sqrt(2.0)
    for i in range(3):
        sets = [sf.GaussianFuzzySet(mu=c, sigma=sig, term=t) for t, c in (("N", -1.0), ("Z", 0.0), ("P", 1.0))]
        fs.add_linguistic_variable(f"s{i}", sf.LinguisticVariable(sets, universe_of_discourse=[-1.0, 1.0]))
    labels = ("N", "Z", "P")
    rules = []
    for k in range(grid.n_rules):
        idx = [int(round(c)) + 1 for c in grid.centers[k]]
        fs.set_crisp_output_value(f"o{k}", float(theta[k, 0]))
        rules.append(
            f"IF (s0 IS {labels[idx[0]]}) AND (s1 IS {labels[idx[1]]}) AND (s2 IS {labels[idx[2]]}) THEN (u IS o{k})"
        )
    fs.add_rules(rules, verbose=False)
    return fs


def bench_control(tab: Table, quick: bool, rec) -> dict[str, Any]:
    g = "control step"
    sc = case1()
    ctrl = sc.controller
    N = len(rec.t)
    refs = [sc.trajectory.sample(float(t)) for t in rec.t]
    Q = [np.array(q) for q in rec.q_meas]
    ts = [float(t) for t in rec.t]
    QQ = np.ascontiguousarray(rec.q_meas)
    RQ = np.ascontiguousarray(np.array([r.q for r in refs]))
    RQD = np.ascontiguousarray(np.array([r.qd for r in refs]))
    U = np.empty_like(QQ)
    U_py = np.empty_like(QQ)

    def from_python() -> None:
        for k in range(N):
            U_py[k] = ctrl.step(ts[k], Q[k], refs[k])

    def in_loop() -> None:
        _step_loop(ctrl.kernel_params, ctrl.kernel_state, QQ, RQ, RQD, U)

    def empty() -> None:
        for k in range(N):
            U_py[k] = Q[k]

    reps = 5 if quick else 21
    t = round_robin(
        {"python": from_python, "loop": in_loop, "empty": empty}, reps, setup={"python": ctrl.reset, "loop": ctrl.reset}
    )
    tab.add(g, "MRAFSC.step, called from Python", t["python"], N)
    tab.add(g, "mrafsc_step in a compiled loop", t["loop"], N, ref=True)
    overhead = statistics.median(t["empty"]) / N
    # The same kernel either way: the commands agree with each other and with the recorded run.
    ctrl.reset()
    from_python()
    ctrl.reset()
    in_loop()
    du = float(np.max(np.abs(U - U_py)))
    du_rec = float(np.max(np.abs(U - rec.volts)))

    # Anchors: one inference of a comparable 27-rule system, on the recorded (normalized) inputs.
    grid, theta = _label_grid()
    X = np.ascontiguousarray(np.clip(rec.s / ctrl.params.scale, -1.0, 1.0))
    centers, inv_s2 = grid.centers, 1.0 / grid.sigma**2
    it = {"k": 0}

    def nxt() -> np.ndarray:
        k = it["k"] = (it["k"] + 1) % N
        return X[k]

    def numpy_one() -> None:
        x = nxt()
        W = np.exp(-np.sum((x - centers) ** 2, axis=1) * inv_s2)
        theta.T @ (W / W.sum())

    try:
        sk = skfuzzy_system(grid)
    except ImportError as exc:  # scikit-fuzzy's control API needs networkx
        sk = None
        print(f"skipping the scikit-fuzzy anchor: {exc}", file=sys.stderr)

    def skfuzzy_one() -> None:
        x = nxt()
        sk.input["s0"], sk.input["s1"], sk.input["s2"] = float(x[0]), float(x[1]), float(x[2])
        sk.compute()
        sk.output["u"]

    sp = simpful_system(grid, theta)

    def simpful_one() -> None:
        x = nxt()
        sp.set_variable("s0", float(x[0]), verbose=False)
        sp.set_variable("s1", float(x[1]), verbose=False)
        sp.set_variable("s2", float(x[2]), verbose=False)
        sp.Sugeno_inference(["u"], verbose=False)

    reps_a = 5 if quick else 11
    n_np, n_sp, n_sk = (200, 50, 5) if quick else (1000, 200, 20)
    a = round_robin({"numpy": numpy_one}, reps_a, number=n_np)
    b = round_robin({"simpful": simpful_one}, reps_a, number=n_sp)
    tab.add(g, "anchor: NumPy, one inference (27 strengths, normalized, theta^T w)", a["numpy"], n_np)
    tab.add(g, "anchor: simpful Sugeno, one inference", b["simpful"], n_sp)
    if sk is not None:
        c = round_robin({"skfuzzy": skfuzzy_one}, reps_a, number=n_sk)
        tab.add(g, "anchor: scikit-fuzzy control API, one inference", c["skfuzzy"], n_sk)
    return {
        "python_loop_overhead_per_step_s": overhead,
        "max_abs_du_python_vs_compiled_loop_V": du,
        "max_abs_du_compiled_loop_vs_recorded_run_V": du_rec,
        "steps": N,
    }


def bench_plant(tab: Table, quick: bool, rec) -> dict[str, Any]:
    g = "plant (one forward dynamics)"
    arm = case1().plant
    K = arm.kernel
    X = np.ascontiguousarray(np.hstack([rec.q, rec.qd]))
    V = np.ascontiguousarray(rec.volts)
    TAU = np.ascontiguousarray(rec.torque)
    N, n = V.shape
    x0, v0, tau0 = X[N // 2].copy(), V[N // 2].copy(), TAU[N // 2].copy()
    q0, qd0 = x0[:n].copy(), x0[n:].copy()
    model = arm.rigid_body.model
    data = model.createData()
    import roboticstoolbox as rtb

    puma = rtb.models.DH.Puma560()
    q6, qd6, tau6 = np.r_[q0, 0, 0, 0], np.r_[qd0, 0, 0, 0], np.r_[tau0, 0, 0, 0]
    Qc, QDc = np.ascontiguousarray(X[:, :n]), np.ascontiguousarray(X[:, n:])
    qdd = np.empty((N, n))
    qdd_fd = np.empty((N, n))
    xnext = np.empty_like(X)

    number = 200 if quick else 2000
    reps = 5 if quick else 15
    n_rtb = max(10, number // 20)
    t = round_robin(
        {
            "arm": lambda: arm.derivatives(0.5, x0, v0),
            "pin": lambda: pin.aba(model, data, q0, qd0, tau0),
        },
        reps,
        number=number,
    )
    r = round_robin({"rtb": lambda: puma.accel(q6, qd6, tau6)}, reps, number=n_rtb)
    c = round_robin(
        {
            "aba": lambda: _aba_loop(K.bare, Qc, QDc, TAU, qdd),
            "fd": lambda: _fd_loop(K.bare, Qc, QDc, TAU, qdd_fd),
            "rk4": lambda: _rk4_loop(K, X, V, 1e-3, 5, xnext),
        },
        reps,
    )
    tab.add(g, "Arm.derivatives (drives + compiled dynamics), from Python", t["arm"], number)
    tab.add(g, "pinocchio.aba, from Python", t["pin"], number)
    tab.add(g, "Robotics Toolbox accel (6-joint DH, wrist at 0), from Python", r["rtb"], n_rtb)
    tab.add(g, "aba_ws in a compiled loop", c["aba"], N, ref=True)
    tab.add(g, "forward_dynamics (3 joints: the straight-line kernel) in a compiled loop", c["fd"], N)
    tab.add(g, "one RK4 stage (arm_rk4, 5 steps per call / 20) in a compiled loop", c["rk4"], N * 20)
    pin_qdd = np.array([pin.aba(model, data, Qc[k], QDc[k], TAU[k]) for k in range(N)])
    return {
        "max_abs_dqdd_aba_ws_vs_pinocchio": float(np.max(np.abs(qdd - pin_qdd))),
        "max_abs_dqdd_forward_dynamics_vs_pinocchio": float(np.max(np.abs(qdd_fd - pin_qdd))),
        "rk4_stages_per_control_step": 20,
    }


# processes ------------------------------------------------------------------------------------
def _time_process(cmd: list[str], env: dict[str, str] | None = None) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    el = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)!r} failed (exit {done.returncode}):\n{done.stderr}")
    return el


def bench_first_use(tab: Table, quick: bool) -> dict[str, Any]:
    g = "first use, 0.5 s case 1, new process"
    code = (
        f"from mrafsc.config import load_scenario; load_scenario({str(CASE1)!r}, overrides={{'simulation': "
        "{'duration': 0.5, 'transient': 0.1}}).run(engine='compiled')"
    )
    imp = "import mrafsc.config, mrafsc.simulation"
    cold: list[float] = []
    warm: list[float] = []
    only_import: list[float] = []
    with tempfile.TemporaryDirectory(prefix="mrafsc-bench-cache-") as tmp:
        for i in range(1 if quick else 2):
            env = {**os.environ, "MRAFSC_CACHE_DIR": str(Path(tmp) / f"c{i}")}
            cold.append(_time_process([sys.executable, "-c", code], env))
            for _ in range(3 if quick else 5):  # in turn, against the cache this cold run filled
                warm.append(_time_process([sys.executable, "-c", code], env))
                only_import.append(_time_process([sys.executable, "-c", imp], env))
    tab.add(g, "cold: MRAFSC_CACHE_DIR empty, every kernel compiled", cold)
    tab.add(g, "warm: the same command again, kernels from the disk cache", warm, ref=True)
    tab.add(g, f"python -c {imp!r} alone", only_import)
    return {"command": code}


def _mrafsc_cli() -> list[str]:
    exe = Path(sys.executable).with_name("mrafsc")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("mrafsc")
    if found is None:
        raise SystemExit("the mrafsc command was not found (pip install -e .)")
    return [found]


def bench_commands(tab: Table, quick: bool, reproduce: bool) -> None:
    g = "commands, whole process"
    cli = _mrafsc_cli()
    with tempfile.TemporaryDirectory(prefix="mrafsc-bench-out-") as tmp:
        _time_process([*cli, "run", "case1", "--out", f"{tmp}/warm"])  # fills the cache if it was empty
        t_run = [_time_process([*cli, "run", "case1", "--out", f"{tmp}/run{i}"]) for i in range(3 if quick else 5)]
        tab.add(g, "mrafsc run case1 --out DIR", t_run, ref=True)
        if reproduce:
            t_rep = [
                _time_process([*cli, "reproduce", "--quick", "--no-progress", "--out", f"{tmp}/rep{i}"])
                for i in range(1 if quick else 3)
            ]
            tab.add(g, "mrafsc reproduce --quick --out DIR", t_rep)


def bench_sweep(tab: Table, runs: int) -> dict[str, Any]:
    """The shipped example sweep (12 s case-1 runs) cut to ``runs`` runs, serially in this process
    (``workers=0``, the reference) and on a Dask LocalCluster of 2 processes; one sweep each,
    per run = execution wall time / runs (``bench_sweep.py`` splits a run into its stages)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_sweep as bs  # benchmarks/ is not a package

    g = f"sweep, example, {runs} runs of 12 s"
    spec = bs.example_spec(runs)
    serial = bs.sweep(spec, 0)
    cluster = bs.sweep(spec, 2)
    tab.add(g, "serial in this process (workers=0), per run", [serial["execution_s"]], serial["runs"], ref=True)
    tab.add(
        g,
        "Dask LocalCluster, 2 workers, per run",
        [cluster["execution_s"]],
        cluster["runs"],
        note=f"{cluster['workers']} workers, {cluster['runs_per_s']:.1f} runs/s, "
        f"{cluster['plant_steps_per_s']:.3g} plant steps/s, "
        f"10,000 runs in {cluster['extrapolated_10000_runs_s'] / 60:.1f} min at this rate",
    )
    return {"serial": serial, "cluster": cluster}


# ------------------------------------------------------------------------------ report
def machine() -> dict[str, Any]:
    info = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "pinocchio": pin.__version__,
        "mrafsc_cache": str(cache_dir()),
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return info


def render_agreement(rows: list[dict[str, Any]]) -> str:
    out = [
        "| case, 12 s | encoder | max abs dq (rad) | max abs du (V) | max abs dRMS (deg) | python wall_time_s |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['case']} | {r['encoder']} | {r['max_abs_dq_rad']:.3g} | {r['max_abs_du_V']:.3g} | "
            f"{r['max_abs_drms_deg']:.3g} | {_fmt(r['python_wall_time_s'])} |"
        )
    return "\n".join(out)


def loop_split(tab: Table, steps: int) -> dict[str, float]:
    """The compiled case-1 loop's time against its parts measured on their own (with the same timer)."""
    what = "wall_time_s" if TIMER[0] is time.perf_counter else "whole call"
    loop = tab.median("closed loop, 12 s case 1", f'simulate(engine="compiled"), {what}')
    stage = tab.median("plant (one forward dynamics)", "one RK4 stage")
    step = tab.median("control step", "mrafsc_step in a compiled loop")
    aba = tab.median(
        "plant (one forward dynamics)", "forward_dynamics (3 joints: the straight-line kernel) in a compiled loop"
    )
    return {
        "loop_s": loop,
        "rk4_stages_s": 20 * steps * stage,
        "aba_in_stages_s": 20 * steps * aba,
        "controller_s": steps * step,
        "rest_s": loop - 20 * steps * stage - steps * step,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 1.2 s Robotics Toolbox loop (x 10)")
    ap.add_argument("--reproduce", action="store_true", help="also time `mrafsc reproduce --quick` (minutes)")
    ap.add_argument(
        "--sweep-runs",
        type=int,
        default=0,
        metavar="N",
        help="also time the example sweep cut to N runs, serially and on 2 workers (default 0: not)",
    )
    ap.add_argument("--json", metavar="OUT", help="write the results to this JSON file (atomically)")
    ap.add_argument(
        "--timer",
        choices=("wall", "thread"),
        default="wall",
        help="wall: time.perf_counter (default); thread: time.thread_time, this thread's CPU time, "
        "for the in-process rows timed here (wall_time_s and the process rows stay wall clock)",
    )
    args = ap.parse_args(argv)
    TIMER[0] = time.perf_counter if args.timer == "wall" else time.thread_time
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    tab = Table()
    bench_calibration(tab, args.quick, "start")
    loop1 = bench_loop_case1(tab, args.quick)
    loop6 = bench_loop_ur5(tab, args.quick)
    rec = loop1["compiled"]
    extra: dict[str, Any] = {"control": bench_control(tab, args.quick, rec), "plant": bench_plant(tab, args.quick, rec)}
    extra["first_use"] = bench_first_use(tab, args.quick)
    bench_commands(tab, args.quick, args.reproduce)
    if args.sweep_runs > 0:
        extra["sweep"] = bench_sweep(tab, args.sweep_runs)
    agree = agreement(loop1, loop6)
    bench_calibration(tab, args.quick, "end")
    load1 = os.getloadavg()
    split = loop_split(tab, extra["control"]["steps"])
    extra.update(
        agreement=agree,
        loop_split=split,
        rms_error_deg_rtb_plant=loop1["rms_error_deg_rtb_plant"],
        rms_error_deg_case1=rec.rms_error_deg().tolist(),
    )

    print(tab.render())
    print()
    print(render_agreement(agree))
    print()
    print(
        f"load average (1, 5, 15 min) before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {os.cpu_count()} CPUs; "
        f"{'quick' if args.quick else 'full'} run, timer {args.timer}, {time.perf_counter() - t_start:.0f} s"
    )
    c, p = extra["control"], extra["plant"]
    print(
        f"same kernel from Python and in a compiled loop: max |du| "
        f"{c['max_abs_du_python_vs_compiled_loop_V']:.3g} V, "
        f"against the recorded run {c['max_abs_du_compiled_loop_vs_recorded_run_V']:.3g} V; "
        f"max |dqdd| aba_ws vs pinocchio.aba {p['max_abs_dqdd_aba_ws_vs_pinocchio']:.3g} rad/s^2, "
        f"forward_dynamics vs pinocchio.aba {p['max_abs_dqdd_forward_dynamics_vs_pinocchio']:.3g} rad/s^2"
    )
    print(
        f"Python loop overhead included in the 'from Python' step row: "
        f"{c['python_loop_overhead_per_step_s'] * 1e9:.0f} ns per step"
    )
    print(
        f"compiled case-1 loop {_fmt(split['loop_s'])} = 48,000 RK4 stages {_fmt(split['rk4_stages_s'])} "
        f"(of which the forward dynamics {_fmt(split['aba_in_stages_s'])}) "
        f"+ 2,400 controller steps {_fmt(split['controller_s'])} "
        f"+ rest (trajectory, encoder, record) {_fmt(split['rest_s'])}, from the rows measured on their own"
    )
    print(
        f"RMS error (deg): case 1 {np.round(rec.rms_error_deg(), 4).tolist()}, on the Robotics Toolbox plant "
        f"{np.round(loop1['rms_error_deg_rtb_plant'], 4).tolist()}"
    )
    if args.json:
        atomic_write_json(
            args.json,
            {
                "machine": machine(),
                "quick": args.quick,
                "timer": args.timer,
                "load_before": list(load0),
                "load_after": list(load1),
                "elapsed_s": time.perf_counter() - t_start,
                "rows": tab.rows,
                "extra": extra,
            },
        )
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
