"""The compiled closed loop (mrafsc.fast.closed_loop) against the readable path.

* the compiled MRAFSC step equals MRAFSC.step to 1e-12 on random sequences (both forms, all
  four laws, e-modification and projection on/off, both reference-model modes, the derivative
  filter, non-finite measurements, reset with q0);
* the compiled trajectories equal Trajectory.sample;
* simulate_fast equals simulate to 1e-9 rad in q at every sample on case 1 (3 s): MIMO and
  SISO, with and without a payload attached mid-run, with encoder quantization, and with
  encoder noise and delay; same metrics;
* supports_fast / run_fast fall back cleanly.

The compiled ABA against Pinocchio is tested in tests/fast/test_dynamics.py.
"""

from __future__ import annotations

import itertools
import zlib
from pathlib import Path

import numpy as np
import pytest

import mrafsc
from mrafsc.config import load_scenario
from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.checks import check_controller
from mrafsc.controllers.mrafsc import MRAFSC, MRAFSCParams
from mrafsc.controllers.pd import PD, PDParams
from mrafsc.fast import kernels
from mrafsc.fast.closed_loop import (
    FastMRAFSC,
    _sample_compiled,
    compile_trajectory,
    controller_params,
    run_fast,
    simulate_fast,
    supports_fast,
)
from mrafsc.metrics import total_variation_rate
from mrafsc.plants.actuators import _net_drive_torque
from mrafsc.trajectories import Constant, Quintic, Shifted, Sinusoid, SpeedSchedule, TimeScaled

CASE1 = Path(mrafsc.__file__).parent / "experiments" / "cases" / "case1.toml"
ARRAYS = ("t", "q", "qd", "q_meas", "q_d", "q_m", "e", "s", "volts", "torque", "theta_norm", "theta_max_abs",
          "ee", "ee_d")


def _case1(duration: float = 3.0, **sections: dict) -> mrafsc.config.Scenario:
    over = {"simulation": {"duration": duration, "transient": min(1.0, duration / 2)}}
    for key, table in sections.items():
        over.setdefault(key, {}).update(table)
    return load_scenario(CASE1, overrides=over)


def _compare(slow, fast, tol_q: float = 1e-9) -> None:
    assert fast.meta["engine"] == "compiled"
    assert fast.q.shape == slow.q.shape
    np.testing.assert_array_equal(fast.t, slow.t)
    dq = np.max(np.abs(fast.q - slow.q))
    assert dq <= tol_q, f"max |dq| = {dq:.3g} rad"
    for name in ARRAYS:
        a, b = getattr(slow, name), getattr(fast, name)
        scale = max(1.0, float(np.max(np.abs(a))))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-7 * scale, err_msg=name)
    ms, mf = slow.metrics(), fast.metrics()
    for key in ms:
        if key != "wall_time_s":
            np.testing.assert_allclose(mf[key], ms[key], rtol=1e-6, atol=1e-9, err_msg=key)
    for key in ("voltage_limit", "q_lower", "q_upper"):
        np.testing.assert_array_equal(getattr(fast, key), getattr(slow, key))
    full = "chattering_tv_full_rate"  # an accumulated float: equal to rounding
    np.testing.assert_allclose(fast.meta[full], slow.meta[full], rtol=1e-9, atol=1e-9)
    assert slow.meta["engine"] == "python"
    skip = ("engine", "engine_reason", full)
    assert {k: v for k, v in fast.meta.items() if k not in skip} == {
        k: v for k, v in slow.meta.items() if k not in skip}


# ------------------------------------------------------------------------------ step kernel
def _random_run(params: MRAFSCParams, rng: np.random.Generator, steps: int, q0=None, ref_nan_at=(3, 21, 29)):
    slow, fast = MRAFSC(params, dt=0.005), FastMRAFSC(params, dt=0.005)
    slow.reset(q0=q0)
    fast.reset(q0=q0)
    n = params.n_joints
    nan_at = {0, 20, 21, 37} if q0 is None else {30}
    ref_nan_at = set(ref_nan_at)
    names = ("theta_", "s_", "e_", "q_m_", "w_")
    got: dict[str, list] = {k: [] for k in ("u", *names)}
    want: dict[str, list] = {k: [] for k in ("u", *names)}
    for k in range(steps):
        q = rng.normal(size=n) * rng.choice([1e-4, 0.03, 1.0])
        if k in nan_at:
            q[rng.integers(n)] = rng.choice([np.nan, np.inf])
        ref = ReferenceSample(q=rng.normal(size=n) * 0.2, qd=rng.normal(size=n), qdd=np.zeros(n))
        if k in ref_nan_at:  # a non-finite reference is a fault too
            getattr(ref, ("q", "qd")[k % 2])[rng.integers(n)] = rng.choice([np.nan, -np.inf])
        want["u"].append(slow.step(k * 0.005, q, ref))
        got["u"].append(fast.step(k * 0.005, q, ref))
        for name in names:
            want[name].append(getattr(slow, name))
            got[name].append(getattr(fast, name))
    for name in got:
        np.testing.assert_allclose(np.array(got[name]), np.array(want[name]), rtol=1e-12, atol=1e-12,
                                   err_msg=f"{name} ({params.form}, {params.law})")
    assert fast.n_faults_ == slow.n_faults_ == len((nan_at | ref_nan_at) & set(range(steps)))


@pytest.mark.parametrize("form", ["mimo", "siso"])
@pytest.mark.parametrize("law", ["gradient", "printed", "saturated", "deadzone"])
def test_step_kernel_equals_readable(form: str, law: str) -> None:
    rng = np.random.default_rng(zlib.crc32(f"{form}-{law}".encode()))  # not hash(): PYTHONHASHSEED varies
    for emod, proj, mode, filt in itertools.product((True, False), (True, False), ("feedforward", "filter"),
                                                    (0.0, 0.02)):
        params = MRAFSCParams(n_joints=3, form=form, law=law, e_modification=emod, projection=proj,
                              reference_mode=mode, derivative_filter=filt, eta=[1000.0, 300.0, 30.0],
                              Phi=[0.3, 0.1, 0.5], theta_max=[2.0, 1.0, 3.0])
        _random_run(params, rng, 45)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_step_kernel_other_sizes_and_q0(n: int) -> None:
    """Other sizes, label sets (unequally spaced labels take the kernel's one-exp-per-label
    path, 9 equally spaced ones its one-exp-per-input path; MIMO has 5**4 = 625 rules), reset
    with q0, and a reference that starts non-finite (the reference model then waits for it)."""
    rng = np.random.default_rng(n)
    for form, labels in (("mimo", (-1.0, -0.3, 0.0, 0.5, 1.0)), ("siso", tuple(np.linspace(-1.0, 1.0, 9)))):
        params = MRAFSCParams(n_joints=n, form=form, labels=labels, sigma=0.7)
        _random_run(params, rng, 50)
        _random_run(params, rng, 35, q0=rng.normal(size=n), ref_nan_at=(0, 1, 12))
        _random_run(params, rng, 30, ref_nan_at=(0, 2))


@pytest.mark.parametrize(("labels", "sigma", "one_exp"), [
    ((-1.0, 0.0, 1.0), 0.1, True),    # equally spaced, (x - c_0)^2 / sigma^2 up to 400: the one-exp path
    ((-1.0, 0.0, 1.0), 0.05, False),  # up to 1600: past the one-exp path's limit, one exp per label
    ((-0.2, 0.0, 0.2), 0.06, True),   # inputs far beyond the outer labels, still one-exp (G ~ e^133)
    ((-0.2, 0.0, 0.2), 0.02, False),  # the same past the limit
    ((0.0,), 1.0, False),             # one label: every basis function is 1
    ((-1.0, 1.0), 2.0, True),         # two labels
    ((-1.0, 1.0), 0.1, False),        # reach^2 / sigma^2 = 400 but G = exp(2 D reach / sigma^2) = e^800
    ((-0.5, 0.5), 0.063, False),      # the same with G ~ e^756
    ((-1.0, -0.3, 0.5), 0.5, False),  # unequally spaced
])
def test_step_kernel_label_sets(labels: tuple[float, ...], sigma: float, one_exp: bool) -> None:
    """The factored fuzzy basis equals the softmax over the rules for narrow and wide widths, on
    the path (one exponential per input, or per label) the case is meant to take."""
    rng = np.random.default_rng(len(labels) * 1000 + int(sigma * 1000))
    for form in ("mimo", "siso"):
        params = MRAFSCParams(n_joints=3, form=form, labels=labels, sigma=sigma)
        assert controller_params(MRAFSC(params, dt=0.005))[kernels.P_ONE_EXP] == (1.0 if one_exp else 0.0)
        _random_run(params, rng, 40)


def test_fast_mrafsc_protocol() -> None:
    for form in ("mimo", "siso"):
        check_controller(lambda form=form: FastMRAFSC(MRAFSCParams(n_joints=3, form=form)), 3)
    c = FastMRAFSC.from_controller(MRAFSC(MRAFSCParams(n_joints=2), dt=0.01))
    assert (c.n_joints, c.dt, c.n_rules) == (2, 0.01, 9)
    with pytest.raises(ValueError, match="q_measured"):
        c.step(0.0, [0.0, 0.0, 0.0], ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2)))
    with pytest.raises(ValueError, match="q_measured"):
        c.step(0.0, np.zeros(3), ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2)))
    with pytest.raises(ValueError, match="reference.q"):
        c.step(0.0, np.zeros(2), ReferenceSample(np.zeros(1), np.zeros(2), np.zeros(2)))
    with pytest.raises(ValueError, match="reference.qd"):
        c.step(0.0, np.zeros(2), ReferenceSample(np.zeros(2), [0.0, 0.0, 0.0], np.zeros(2)))
    with pytest.raises(ValueError, match="q_measured"):
        c.step(0.0, np.zeros((2, 1)), ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2)))
    u = c.step(0.0, [0.1, 0.0], ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2)))  # list accepted
    assert u.shape == (2,)


def test_step_loop_equals_python_calls() -> None:
    rng = np.random.default_rng(7)
    c = FastMRAFSC(MRAFSCParams(n_joints=3))
    Q, RQ, RQD = (rng.normal(size=(50, 3)) * 0.1 for _ in range(3))
    U = np.empty((50, 3))
    kernels.mrafsc_step_loop(c._P, c._S, Q, RQ, RQD, U)
    c.reset()
    for k in range(50):
        np.testing.assert_array_equal(c.step(0.0, Q[k], ReferenceSample(RQ[k], RQD[k], RQD[k])), U[k])


# ------------------------------------------------------------------------------ building blocks
def test_pairwise_sum_is_numpys() -> None:
    rng = np.random.default_rng(3)
    for count in (0, 1, 3, 7, 8, 9, 27, 81, 127, 128, 129, 243, 1000, 2187):
        a = rng.normal(size=count + 5) * rng.uniform(0, 1e4, count + 5)
        assert kernels.pairwise_sum(a, 5, count) == np.sum(a[5:])


def test_drive_kernel_equals_arm() -> None:
    sc = _case1(1.0, plant={"backlash": 0.01})
    P = np.array(sc.plant.drives._kernel_params)  # writable, as the closed loop passes it
    rng = np.random.default_rng(5)
    out = np.empty(3)
    for _ in range(200):
        x = rng.normal(size=6) * [1, 1, 1, 0.1, 0.1, 0.1]
        v = rng.normal(size=3) * 8
        kernels.drive_torque_into(v, x, P, out)
        np.testing.assert_array_equal(out, _net_drive_torque(v, x, P))


def _custom_trajectory():
    class Ramp(Sinusoid):  # a subclass is not a Sinusoid for the compiled loop
        pass

    return Ramp(np.ones(3), np.ones(3))


@pytest.mark.parametrize(
    "traj",
    [
        Sinusoid.paper(3.44, offset=(0.0, 0.5, -0.5)),
        SpeedSchedule.paper_case_3a(mode="continuous"),
        SpeedSchedule.paper_case_3a(mode="literal"),
        Shifted(TimeScaled(SpeedSchedule.paper_case_3a(), 0.43, t_offset=0.2), np.array([0.0, 0.5, -0.5])),
        TimeScaled(Shifted(Sinusoid.paper(8.0), np.array([0.1, 0.2, 0.3])), 0.5),
        Constant(np.array([0.1, -0.2, 0.3])),
        Quintic(np.zeros(3), np.array([0.5, -0.5, 1.0]), 1.0, 3.5),
    ],
    ids=["sine", "schedule-continuous", "schedule-literal", "shifted-scaled-schedule", "scaled-shifted",
         "constant", "quintic"],
)
def test_compiled_trajectory_equals_sample(traj) -> None:
    prog = compile_trajectory(traj, 3)
    times = np.r_[np.linspace(0.0, 40.0, 801), 8.0, 8.0 + 1e-12, 18.6046511627907 + 0.2]
    want = [traj.sample(float(t)) for t in times]
    got = [_sample_compiled(prog, t) for t in times]
    for i, name in enumerate(("q", "qd", "qdd")):
        np.testing.assert_allclose(np.array([g[i] for g in got]), np.array([getattr(w, name) for w in want]),
                                   rtol=1e-14, atol=1e-14, err_msg=name)


def test_unsupported_trajectory_names_its_type() -> None:
    with pytest.raises(NotImplementedError, match="Ramp"):
        compile_trajectory(Shifted(_custom_trajectory(), np.zeros(3)))


# ------------------------------------------------------------------------------ closed loop
@pytest.mark.parametrize(
    "label, sections",
    [
        ("mimo", {}),
        ("siso", {"controller": {"kind": "siso"}}),
        ("mimo-payload", {"plant": {"payload_mass": 10.0, "payload_attach_time": 1.2}}),
        ("siso-payload", {"controller": {"kind": "siso"}, "plant": {"payload_mass": 10.0}}),
        ("noise-delay", {"sensor": {"noise_std": 2e-4, "delay_samples": 2}, "simulation": {"seed": 3}}),
    ],
)
def test_closed_loop_equals_readable(label: str, sections: dict) -> None:
    sc = _case1(3.0 if label in ("mimo", "siso") else 2.0, **sections)
    assert supports_fast(sc) == (True, "")
    slow = sc.run(engine="python")
    theta_slow = sc.controller.theta_.copy()
    fast = simulate_fast(sc)
    _compare(slow, fast)
    # The controller is left in the run's final state, as after simulate().
    np.testing.assert_allclose(sc.controller.theta_, theta_slow, rtol=1e-9, atol=1e-12)


def test_closed_loop_equals_readable_over_12_s_without_quantization() -> None:
    """Issue 5: the whole 12 s case-1 run on the compiled path equals the readable Pinocchio path
    to 1e-9 rad at every sample when the loop is smooth (ideal encoder). With quantization the
    two part for good once a rounding-level difference flips an encoder count (after ~10 s in
    case 1): the readable loop started 1e-15 rad off parts from itself the same way
    (benchmarks/README.md), so the 3 s tests above carry quantization and this one does not."""
    sc = _case1(12.0, sensor={"enabled": False})
    assert sc.encoder is None
    slow = sc.run(engine="python")
    fast = simulate_fast(sc)
    _compare(slow, fast)


def test_decimated_record_keeps_the_full_rate_total_variation() -> None:
    """With record_every > 1 the chattering metric is the loop's full-rate total variation: equal,
    on both engines, to the total variation of the same run recorded at every step (the record
    stride does not change the run), which a decimated record alone underestimates."""
    full = _case1(2.0)
    dec = _case1(2.0, simulation={"record_every": 4})
    ref_slow = full.run(engine="python")
    ref = np.asarray(ref_slow.metrics()["chattering_tv"])
    # The accumulator equals the record's own total variation when every step is recorded.
    np.testing.assert_allclose(ref_slow.meta["chattering_tv_full_rate"], ref, rtol=1e-12)
    for result in (dec.run(engine="python"), simulate_fast(dec)):
        tv = np.asarray(result.metrics()["chattering_tv"])
        np.testing.assert_allclose(tv, ref, rtol=1e-9)
        lower = total_variation_rate(result.volts, result.t, result.mask)
        assert np.all(lower < tv)  # what the decimated record alone would report


def test_closed_loop_stride_theta_history_and_parts() -> None:
    sc = _case1(1.5, simulation={"record_every": 3, "record_theta": True}, plant={"payload_mass": 5.0,
                                                                               "payload_attach_time": 0.7})
    slow = sc.run(engine="python")
    fast_ctrl = FastMRAFSC.from_controller(sc.controller)
    fast = simulate_fast(sc.plant, fast_ctrl, sc.trajectory, sc.simulation, encoder=sc.encoder,
                         meta={"scenario": sc.name, "config": sc.source})
    assert fast.meta["controller"] == "FastMRAFSC"
    fast.meta["controller"] = "MRAFSC"
    _compare(slow, fast)
    np.testing.assert_allclose(fast.theta, slow.theta, rtol=0, atol=1e-9)


def test_run_fast_and_fallback() -> None:
    sc = _case1(0.5)
    assert run_fast(sc).meta["engine"] == "compiled"
    disturbed = _case1(0.5, plant={"disturbance": {"amplitude": [1.0, 0.0, 0.0], "omega": 2.0}})
    ok, why = supports_fast(disturbed)
    assert not ok and "disturbance" in why
    res = run_fast(disturbed)
    assert res.meta["engine"] == "python" and "disturbance" in res.meta["engine_reason"]
    with pytest.raises(NotImplementedError, match="disturbance"):
        run_fast(disturbed, fallback=False)
    with pytest.raises(NotImplementedError, match="disturbance"):
        simulate_fast(disturbed)
    pd = PD(PDParams(n_joints=3, kp=10.0, kd=1.0), dt=sc.simulation.dt)
    ok, why = supports_fast(sc.plant, pd, sc.trajectory, sc.simulation)
    assert not ok and "PD" in why
    traj = Shifted(_custom_trajectory(), np.zeros(3))
    ok, why = supports_fast(sc.plant, sc.controller, traj, sc.simulation, encoder=sc.encoder)
    assert not ok and "Ramp" in why
    with pytest.raises(TypeError):
        simulate_fast(sc, sc.controller)
