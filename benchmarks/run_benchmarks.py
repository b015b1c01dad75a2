"""Issue 5 benchmarks: the compiled MRAFSC step and closed loop against the readable path and anchors.

One process, medians over repeats (``timeit``), printed as a table with ratios to each
group's reference row (marked ``*``):

control step (MIMO, 27 rules, adaptive law included), per step
    readable :meth:`MRAFSC.step` called from Python; :class:`FastMRAFSC.step` called from
    Python; the compiled step inside a compiled loop (*). Each is fed the measured angles and
    references of a 12 s case-1 run (2400 steps, the controller reset before every repeat),
    timed round-robin. Anchors: one inference of a comparable 27-rule, 3-input Gaussian system
    with scikit-fuzzy's control API (Mamdani, centroid), with simpful (zero-order Sugeno,
    product AND) and with plain NumPy (:func:`mrafsc.fuzzy.fuzzy_basis` + theta^T w); none of
    them adapts.
plant, per forward-dynamics evaluation (PUMA 560 joints 1-3, wrist locked)
    readable :meth:`Arm.derivatives` (drives + Pinocchio ``aba``) and ``pinocchio.aba`` called
    from Python; Robotics Toolbox ``accel`` (``rtb.models.DH.Puma560``, 6 joints, wrist at 0);
    the compiled ABA of :mod:`mrafsc.fast.dynamics` in a compiled loop (*); one RK4 stage of
    the compiled loop (drives + ABA), from 5 RK4 steps per call.
machine calibration (run first and last)
    a dependent multiply-add chain and libm ``exp`` in numba loops: this shared VM's speed
    varies by up to 2x with its neighbours, so compare rows of one run, or scale by these.
closed loop, 12 s case 1 (2400 control steps, 5 RK4 steps each)
    :func:`mrafsc.simulation.simulate` on the Pinocchio plant; :func:`simulate_fast` (*); the
    readable loop on a Robotics Toolbox plant (``accel`` as the plant, run once).
sweep, the shipped example cut to ``--sweep-runs`` runs (default 400; 12 s case-1 runs)
    :func:`mrafsc.sweep.run_sweep` serially in this process (``workers=0``, *) and on a Dask
    LocalCluster of 2 processes, per run (execution wall time / runs), with runs/s, plant steps/s
    (RK4 steps of the arm) and the extrapolation to 10,000 runs (``benchmarks/bench_sweep.py``
    splits a run into its stages).

    python benchmarks/run_benchmarks.py                 # full (about 2 minutes)
    python benchmarks/run_benchmarks.py --quick         # fewer repeats, 1.2 s RTB loop (x10)
    python benchmarks/run_benchmarks.py --json out.json # also write the results (atomically)
    python benchmarks/run_benchmarks.py --timer thread  # this thread's CPU time instead of wall time
    python benchmarks/run_benchmarks.py --sweep-runs 0  # without the sweep group

Not a test: timings depend on the machine and its load; the load average is printed and
stored. The first run compiles the numba kernels (cached afterwards); the compilation is
not timed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import statistics
import sys
import time
import timeit
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pinocchio as pin

import mrafsc
from mrafsc.config import load_scenario
from mrafsc.fast import dynamics as dyn
from mrafsc.fast import kernels
from mrafsc.fast.closed_loop import FastMRAFSC, _compile_plant, simulate_fast
from mrafsc.fuzzy import RuleGrid, fuzzy_basis
from mrafsc.io import atomic_write_json
from mrafsc.plants.actuators import _net_drive_torque
from mrafsc.simulation import simulate

CASE1 = Path(mrafsc.__file__).parent / "experiments" / "cases" / "case1.toml"
TIMER = [time.perf_counter]  # --timer thread: time.thread_time (CPU time of this thread)


# ------------------------------------------------------------------------------ helpers
class Table:
    """Collected rows: group, label, median and min time per call (s), repeats, reference flag."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def add(self, group: str, label: str, times: list[float], per: int, *, ref: bool = False,
            note: str = "") -> dict[str, Any]:
        row = {"group": group, "label": label, "median_s": statistics.median(times) / per,
               "min_s": min(times) / per, "repeats": len(times), "calls_per_repeat": per, "reference": ref,
               "note": note}
        self.rows.append(row)
        return row

    def render(self) -> str:
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in self.rows:
            groups.setdefault(r["group"], []).append(r)
        out = ["| group | what | median | min | ratio (median / *) | repeats |",
               "|---|---|---:|---:|---:|---:|"]
        for g, rows in groups.items():
            ref = next((r for r in rows if r["reference"]), rows[0])
            for r in rows:
                r["ratio"] = r["median_s"] / ref["median_s"]
                mark = " *" if r is ref else ""
                label = r["label"] + mark + (f" ({r['note']})" if r["note"] else "")
                out.append(f"| {g} | {label} | {_fmt(r['median_s'])} | {_fmt(r['min_s'])} | "
                           f"{r['ratio']:.3g} | {r['repeats']} |")
        return "\n".join(out)


def _fmt(s: float) -> str:
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    if s >= 1e-6:
        return f"{s * 1e6:.3g} us"
    return f"{s * 1e9:.3g} ns"


def round_robin(funcs: dict[str, Any], repeats: int, number: int = 1) -> dict[str, list[float]]:
    """``timeit`` each callable ``number`` times per repeat, the callables in turn every repeat,
    so that a change of machine load affects all of them alike."""
    timers = {k: timeit.Timer(f, timer=TIMER[0]) for k, f in funcs.items()}
    with contextlib.redirect_stdout(io.StringIO()):  # warm up (and compile); simpful prints a banner
        for f in funcs.values():
            f()
    out: dict[str, list[float]] = {k: [] for k in funcs}
    for _ in range(repeats):
        for k, tm in timers.items():
            out[k].append(tm.timeit(number=number))
    return out


def case1(duration: float = 12.0, **sections: dict):
    over = {"simulation": {"duration": duration, "transient": min(2.0, duration / 2)}, **sections}
    return load_scenario(CASE1, overrides=over)


# ------------------------------------------------------------------------------ compiled loops
@numba.njit(cache=True)
def _fd_loop(kernel, ch, Q, QD, TAU, out):  # pragma: no cover - compiled
    """``kernel`` (a ``*_ws`` forward-dynamics kernel of mrafsc.fast.dynamics) on every row."""
    R, p, axis, mass, com, inertia, arm, g = ch
    work = np.empty(dyn.work_shape(Q.shape[1]))
    qdd = np.empty(Q.shape[1])
    for k in range(Q.shape[0]):
        kernel(R, p, axis, mass, com, inertia, arm, g, Q[k], QD[k], TAU[k], qdd, work)
        for i in range(qdd.shape[0]):
            out[k, i] = qdd[i]


@numba.njit(cache=True)
def _rk4_loop(ch, DP, X, U, h, sub, out):  # pragma: no cover - compiled
    n = U.shape[1]
    buf = np.empty((9, 2 * n))
    work = np.empty(dyn.work_shape(n))
    x = np.empty(2 * n)
    for k in range(X.shape[0]):
        for r in range(2 * n):
            x[r] = X[k, r]
        kernels.rk4_substeps(0.0, h, sub, x, U[k], ch, ch, np.inf, np.inf, DP, buf, work)
        for r in range(2 * n):
            out[k, r] = x[r]


@numba.njit(cache=True)
def _calib_fma(n):  # pragma: no cover - compiled
    acc = 0.0
    for k in range(n):
        acc = acc * 0.999999 + 1e-9 * k
    return acc


@numba.njit(cache=True)
def _calib_exp(x, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = np.exp(x[k])


def bench_calibration(tab: Table, quick: bool, when: str) -> None:
    """Two fixed workloads that show how fast this machine is right now (it varies on shared VMs)."""
    g = "machine calibration"
    n = 200_000
    x = -np.linspace(0.0, 12.0, n)
    out = np.empty(n)
    reps = 5 if quick else 15
    t = round_robin({"fma": lambda: _calib_fma(n), "exp": lambda: _calib_exp(x, out)}, reps)
    tab.add(g, f"dependent multiply-add (numba loop), per iteration, {when}", t["fma"], n,
            ref=when == "start")
    tab.add(g, f"libm exp (numba loop), per call, {when}", t["exp"], n)


# ------------------------------------------------------------------------------ fuzzy anchors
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
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)
    return sim


def simpful_system(grid: RuleGrid, theta: np.ndarray):
    """The same 27 rules as a zero-order Sugeno system (rule k outputs theta[k, 0]), product AND."""
    import simpful as sf

    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    sig = 1.0 / np.sqrt(2.0)
    for i in range(3):
        sets = [sf.GaussianFuzzySet(mu=c, sigma=sig, term=t)
                for t, c in (("N", -1.0), ("Z", 0.0), ("P", 1.0))]
        fs.add_linguistic_variable(f"s{i}", sf.LinguisticVariable(sets, universe_of_discourse=[-1.0, 1.0]))
    labels = ("N", "Z", "P")
    rules = []
    for k in range(grid.n_rules):
        idx = [int(round(c)) + 1 for c in grid.centers[k]]
        fs.set_crisp_output_value(f"o{k}", float(theta[k, 0]))
        rules.append(f"IF (s0 IS {labels[idx[0]]}) AND (s1 IS {labels[idx[1]]}) AND (s2 IS {labels[idx[2]]}) "
                     f"THEN (u IS o{k})")
    fs.add_rules(rules, verbose=False)
    return fs


# ------------------------------------------------------------------------------ RTB plant
class RTBPuma3:
    """PUMA 560 joints 1-3 on Robotics Toolbox for the readable loop: ``accel`` is the plant.

    ``rtb.models.DH.Puma560().nofriction()`` with the wrist at q = qd = 0 and zero wrist
    torque; joints 1-3 get the mrafsc drives' torque (saturation, gear friction), and only
    their accelerations are integrated (RTB has no locked-joint model, so the wrist's reaction
    on joints 1-3 is not that of mrafsc's locked wrist: a timing anchor, not a reference).
    """

    def __init__(self, arm: Any) -> None:
        import roboticstoolbox as rtb

        self.robot = rtb.models.DH.Puma560().nofriction()
        self.n_joints = 3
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


# ------------------------------------------------------------------------------ groups
def bench_control(tab: Table, quick: bool) -> dict[str, Any]:
    g = "control step"
    sc = case1()
    rec = simulate_fast(sc)
    N = len(rec.t)
    refs = [sc.trajectory.sample(float(t)) for t in rec.t]
    Q = [np.array(q) for q in rec.q_meas]
    ts = [float(t) for t in rec.t]
    slow = sc.controller
    fast = FastMRAFSC.from_controller(slow)
    QQ = np.ascontiguousarray(rec.q_meas)
    RQ = np.ascontiguousarray(np.array([r.q for r in refs]))
    RQD = np.ascontiguousarray(np.array([r.qd for r in refs]))
    U = np.empty_like(QQ)

    def readable() -> None:
        slow.reset()
        for k in range(N):
            slow.step(ts[k], Q[k], refs[k])

    def fast_py() -> None:
        fast.reset()
        for k in range(N):
            fast.step(ts[k], Q[k], refs[k])

    def in_loop() -> None:
        fast.reset()
        kernels.mrafsc_step_loop(fast._P, fast._S, QQ, RQ, RQD, U)

    def empty() -> None:
        for k in range(N):
            ts[k], Q[k], refs[k]

    reps = 5 if quick else 21
    t = round_robin({"readable": readable, "fast": fast_py, "loop": in_loop, "empty": empty}, reps)
    tab.add(g, "readable MRAFSC.step, called from Python", t["readable"], N)
    tab.add(g, "FastMRAFSC.step, called from Python", t["fast"], N)
    tab.add(g, "compiled step in a compiled loop", t["loop"], N, ref=True)
    overhead = statistics.median(t["empty"]) / N

    # Agreement of the step outputs on the recorded sequence.
    slow.reset()
    fast.reset()
    du = max(float(np.max(np.abs(slow.step(ts[k], Q[k], refs[k]) - fast.step(ts[k], Q[k], refs[k]))))
             for k in range(N))

    # Anchors: one inference of a comparable 27-rule system.
    grid, theta = _label_grid()
    X = np.ascontiguousarray(np.clip(rec.s / slow.params.scale, -1.0, 1.0))  # the recorded fuzzy inputs
    it = {"k": 0}

    def nxt() -> np.ndarray:
        k = it["k"] = (it["k"] + 1) % N
        return X[k]

    def numpy_one() -> None:
        x = nxt()
        w = fuzzy_basis(x, grid.centers, grid.widths)
        theta.T @ w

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
    a = round_robin({"numpy": numpy_one, "simpful": simpful_one}, reps_a, number=200 if quick else 1000)
    tab.add(g, "anchor: NumPy, one inference (basis + theta^T w)", a["numpy"], 200 if quick else 1000)
    tab.add(g, "anchor: simpful Sugeno, one inference", a["simpful"], 200 if quick else 1000)
    if sk is not None:
        b = round_robin({"skfuzzy": skfuzzy_one}, reps_a, number=20 if quick else 100)
        tab.add(g, "anchor: scikit-fuzzy control API, one inference", b["skfuzzy"], 20 if quick else 100)
    return {"python_loop_overhead_per_step_s": overhead, "max_abs_du_fast_vs_readable_V": du, "steps": N}


def bench_plant(tab: Table, quick: bool) -> dict[str, Any]:
    g = "plant (one forward dynamics)"
    sc = case1()
    rec = simulate_fast(sc)
    arm = sc.plant
    pl = _compile_plant(arm)
    X = np.ascontiguousarray(np.hstack([rec.q, rec.qd]))
    V = np.ascontiguousarray(rec.volts)
    TAU = np.ascontiguousarray(rec.torque)
    N = X.shape[0]
    x0, v0, tau0 = X[N // 2].copy(), V[N // 2].copy(), TAU[N // 2].copy()
    q0, qd0 = x0[:3].copy(), x0[3:].copy()
    model = arm.rigid_body.model
    data = model.createData()
    import roboticstoolbox as rtb

    puma = rtb.models.DH.Puma560()
    q6, qd6, tau6 = np.r_[q0, 0, 0, 0], np.r_[qd0, 0, 0, 0], np.r_[tau0, 0, 0, 0]
    out = np.empty((N, 3))
    out2 = np.empty((N, 6))
    out3 = np.empty((N, 3))
    Qc = np.ascontiguousarray(X[:, :3])
    QDc = np.ascontiguousarray(X[:, 3:])

    number = 200 if quick else 2000
    reps = 5 if quick else 15
    t = round_robin({
        "arm": lambda: arm.derivatives(0.5, x0, v0),
        "pin": lambda: pin.aba(model, data, q0, qd0, tau0),
    }, reps, number=number)
    r = round_robin({"rtb": lambda: puma.accel(q6, qd6, tau6)}, reps, number=max(10, number // 20))
    c = round_robin({
        "aba": lambda: _fd_loop(dyn.aba_ws, pl["bare"], Qc, QDc, TAU, out),
        "fd": lambda: _fd_loop(dyn.forward_dynamics_ws, pl["bare"], Qc, QDc, TAU, out3),
        "rk4": lambda: _rk4_loop(pl["bare"], pl["drive"], X, V, 1e-3, 5, out2),
    }, reps)
    tab.add(g, "readable Arm.derivatives (drives + Pinocchio aba), from Python", t["arm"], number)
    tab.add(g, "pinocchio.aba, from Python", t["pin"], number)
    tab.add(g, "Robotics Toolbox accel (6-joint DH, wrist at 0), from Python", r["rtb"],
            max(10, number // 20))
    tab.add(g, "compiled ABA (mrafsc.fast.dynamics.aba_ws) in a compiled loop", c["aba"], N, ref=True)
    tab.add(g, f"compiled forward_dynamics_ws ({dyn.FORWARD_DYNAMICS_METHOD}) in a compiled loop", c["fd"], N)
    tab.add(g, "compiled RK4 stage (drives + forward dynamics) in a compiled loop", c["rk4"], N * 20)
    # Agreement of the compiled kernels with Pinocchio on the recorded states.
    pin_qdd = np.array([pin.aba(model, data, Qc[k], QDc[k], TAU[k]) for k in range(N)])
    return {"max_abs_dqdd_compiled_vs_pinocchio": float(max(np.max(np.abs(out - pin_qdd)),
                                                            np.max(np.abs(out3 - pin_qdd)))),
            "rk4_stages_per_control_step": 20}


def bench_loop(tab: Table, quick: bool) -> dict[str, Any]:
    g = "closed loop, 12 s case 1"
    sc = case1()
    fast_res = simulate_fast(sc)
    reps_fast = 5 if quick else 15
    reps_slow = 1 if quick else 3
    t = round_robin({"fast": lambda: simulate_fast(sc)}, reps_fast)
    s = round_robin({"slow": lambda: sc.run()}, reps_slow)
    slow_res = sc.run()
    sc_ideal = case1(sensor={"enabled": False})  # no quantization: the loop is smooth
    dq_ideal = float(np.max(np.abs(simulate_fast(sc_ideal).q - sc_ideal.run().q)))
    tab.add(g, "readable simulate (Python loop, Pinocchio plant)", s["slow"], 1)
    tab.add(g, "simulate_fast (compiled loop)", t["fast"], 1, ref=True)
    if TIMER[0] is time.perf_counter:
        inner = [simulate_fast(sc).wall_time_s for _ in range(reps_fast)]
        tab.add(g, "simulate_fast, compiled kernel only (wall_time_s)", inner, 1)

    # Robotics Toolbox plant in the readable loop (accel as the plant): it takes seconds.
    dur = 1.2 if quick else 12.0
    sc_r = case1(dur)
    rtb_plant = RTBPuma3(sc_r.plant)
    t0 = TIMER[0]()
    rtb_res = simulate(rtb_plant, sc_r.controller, sc_r.trajectory, sc_r.simulation, encoder=sc_r.encoder)
    el = TIMER[0]() - t0
    scale = 12.0 / dur
    tab.add(g, "readable loop on Robotics Toolbox accel", [el * scale], 1,
            note="1.2 s run x 10" if quick else "one run")
    return {
        "max_abs_dq_fast_vs_readable_rad": float(np.max(np.abs(fast_res.q - slow_res.q))),
        "max_abs_dq_fast_vs_readable_no_quantization_rad": dq_ideal,
        "rms_error_deg_readable": slow_res.rms_error().tolist(),
        "rms_error_deg_fast": fast_res.rms_error().tolist(),
        "rms_error_deg_rtb_plant": rtb_res.rms_error().tolist(),
        "rtb_loop_duration_s": dur,
    }


def bench_sweep(tab: Table, runs: int) -> dict[str, Any]:
    """``mrafsc sweep`` on the shipped example (12 s runs), cut to ``runs`` runs: serially in this
    process (``workers=0``, the reference) and on a Dask LocalCluster of 2 processes. One sweep
    each (a sweep is itself a median-free aggregate of ``runs`` runs); per-run time = execution
    wall time / runs."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_sweep as bs  # noqa: PLC0415 - benchmarks/ is not a package

    g = f"sweep, example, {runs} runs of 12 s"
    spec = bs.example_spec(runs)
    serial = bs.sweep(spec, 0)
    cluster = bs.sweep(spec, 2)
    tab.add(g, "serial in this process (workers=0), per run", [serial["execution_s"]], serial["runs"], ref=True)
    tab.add(g, "Dask LocalCluster, 2 workers, per run", [cluster["execution_s"]], cluster["runs"],
            note=f"{cluster['workers']} workers used, {cluster['runs_per_s']:.1f} runs/s, "
                 f"{cluster['plant_steps_per_s']:.3g} plant steps/s, "
                 f"10,000 runs in {cluster['extrapolated_10000_runs_s'] / 60:.1f} min at this rate")
    return {"serial": serial, "cluster": cluster}


def machine() -> dict[str, Any]:
    info = {"python": sys.version.split()[0], "platform": platform.platform(),
            "processor": platform.processor(), "cpus": os.cpu_count(), "numpy": np.__version__,
            "numba": numba.__version__, "pinocchio": pin.__version__}
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return info


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 1.2 s Robotics Toolbox loop")
    ap.add_argument("--json", metavar="OUT", help="write the results to this JSON file (atomically)")
    ap.add_argument("--sweep-runs", type=int, default=None, metavar="N",
                    help="runs of the example sweep to time serially and on 2 workers (default 400, "
                         "--quick 100; 0 skips; needs the sweep extra, dask)")
    ap.add_argument("--timer", choices=("wall", "thread"), default="wall",
                    help="wall: time.perf_counter (default); thread: time.thread_time, this thread's CPU "
                         "time (not counting time descheduled by other processes)")
    args = ap.parse_args(argv)
    TIMER[0] = time.perf_counter if args.timer == "wall" else time.thread_time
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    tab = Table()
    bench_calibration(tab, args.quick, "start")
    extra = {"control": bench_control(tab, args.quick), "plant": bench_plant(tab, args.quick),
             "loop": bench_loop(tab, args.quick)}
    n_sweep = (100 if args.quick else 400) if args.sweep_runs is None else args.sweep_runs
    if n_sweep > 0:
        try:
            import distributed  # noqa: F401, PLC0415
        except ImportError:
            print("sweep rows skipped: dask.distributed is not installed (pip install -e '.[sweep]')")
        else:
            extra["sweep"] = bench_sweep(tab, n_sweep)
    bench_calibration(tab, args.quick, "end")
    load1 = os.getloadavg()
    print(tab.render())
    print()
    print(f"load average (1, 5, 15 min) before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {os.cpu_count()} CPUs")
    c, p, lp = extra["control"], extra["plant"], extra["loop"]
    dq = lp["max_abs_dq_fast_vs_readable_rad"]
    dq0 = lp["max_abs_dq_fast_vs_readable_no_quantization_rad"]
    print(f"agreement: max |dq| simulate_fast vs simulate (12 s): {dq0:.3g} rad with an ideal encoder, "
          f"{dq:.3g} rad with quantization (the runs part once a rounding-level difference flips a count); "
          f"max |du| FastMRAFSC vs MRAFSC: {c['max_abs_du_fast_vs_readable_V']:.3g} V; "
          f"max |dqdd| compiled kernels vs Pinocchio: {p['max_abs_dqdd_compiled_vs_pinocchio']:.3g} rad/s^2")
    print(f"Python loop overhead included in the Python-called step rows: "
          f"{c['python_loop_overhead_per_step_s'] * 1e9:.0f} ns per step")
    print(f"RMS error (deg): readable {np.round(lp['rms_error_deg_readable'], 4).tolist()}, "
          f"compiled {np.round(lp['rms_error_deg_fast'], 4).tolist()}, RTB plant "
          f"{np.round(lp['rms_error_deg_rtb_plant'], 4).tolist()}")
    if args.json:
        atomic_write_json(args.json, {"machine": machine(), "quick": args.quick, "timer": args.timer,
                                      "load_before": list(load0),
                                      "load_after": list(load1), "elapsed_s": time.perf_counter() - t_start,
                                      "rows": tab.rows, "extra": extra})
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
