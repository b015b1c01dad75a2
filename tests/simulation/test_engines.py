"""The one closed loop: the compiled and the Python engine, their agreement and the choice between them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import mrafsc
from mrafsc.config import load_scenario, merge, scenario_from_dict
from mrafsc.controllers import PD, PDParams
from mrafsc.simulation import SimulationConfig, compiled_support, simulate
from mrafsc.trajectories import Shifted, Sinusoid

CASES = Path(mrafsc.__file__).parent / "experiments" / "cases"


def _scenario(case: str, duration: float, **sections: dict):
    over = {"simulation": {"duration": duration, "transient": min(1.0, duration / 2)}}
    for key, table in sections.items():
        over.setdefault(key, {}).update(table)
    return load_scenario(CASES / f"{case}.toml", overrides=over)


def _agree(a, b, tol: float = 1e-9) -> None:
    """Two runs of one scenario, one per engine, agree sample by sample."""
    assert {a.meta["engine"], b.meta["engine"]} == {"compiled", "python"}
    np.testing.assert_array_equal(a.t, b.t)
    dq = float(np.max(np.abs(a.q - b.q)))
    assert dq <= tol, f"max |dq| = {dq:.3g} rad"
    for name, x in a.arrays().items():  # every recorded array of the result
        y = getattr(b, name)
        scale = max(1.0, float(np.max(np.abs(x))))
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-9 * scale, err_msg=name)
    ma, mb = a.metrics(), b.metrics()
    for key in ma:
        if key != "wall_time_s":
            np.testing.assert_allclose(mb[key], ma[key], rtol=1e-9, atol=1e-12, err_msg=key)


def _both(sc):
    return sc.run(engine="compiled"), sc.run(engine="python")


@pytest.mark.parametrize("law", ["gradient", "printed", "saturated", "deadzone", "sign_fix"])
@pytest.mark.parametrize("form", ["mimo", "siso"])
def test_engines_agree_on_the_puma_over_12_s(form: str, law: str) -> None:
    # Ideal encoder (no quantization): any difference would grow, nothing rounds it away.
    ctrl = {"form": form, "law": law, "kind": "mrafsc" if form == "mimo" else "siso"}
    if law == "deadzone":
        ctrl["Phi"] = 0.3
    sc = _scenario("case1", 12.0, sensor={"enabled": False}, controller=ctrl)
    _agree(*_both(sc))


@pytest.mark.parametrize("variant", ["mimo", "siso"])
def test_engines_agree_on_the_ur5_with_six_joints_over_12_s(variant: str) -> None:
    sc = _scenario("ur5_6dof", 12.0, sensor={"enabled": False})
    if variant == "siso":
        sc = scenario_from_dict(
            merge(sc.source, {"controller": {"kind": "siso", "form": "siso", "eta": 53.0, "mu": 0.11}})
        )
    a, b = _both(sc)
    _agree(a, b)
    assert a.theta_norm[-1] > 0.1  # it adapted: the agreement is not that of two idle loops


def test_engines_agree_with_quantization_noise_delay_payload_and_filter() -> None:
    sc = _scenario(
        "case1",
        3.0,
        sensor={"noise_std": 2e-4, "delay_samples": 2},
        plant={"payload_mass": 5.0, "payload_attach_time": 1.0},
        controller={"reference_mode": "filter", "derivative_filter": 0.01},
    )
    _agree(*_both(sc))


def test_decimated_record_and_theta_history_agree() -> None:
    sc = _scenario("case2", 2.0, simulation={"record_every": 3, "record_theta": True})
    a, b = _both(sc)
    _agree(a, b)
    np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-12)
    assert a.theta.shape == (len(a.t), 27, 3)
    # the full-rate total variation, accumulated at every control step by either engine
    np.testing.assert_allclose(a.meta["chattering_tv_full_rate"], b.meta["chattering_tv_full_rate"], rtol=1e-12)


def test_controller_ends_in_the_runs_state_on_either_engine() -> None:
    sc = _scenario("case1", 1.0)
    a = sc.run(engine="compiled")
    theta_a = sc.controller.theta_
    b = sc.run(engine="python")
    np.testing.assert_allclose(sc.controller.theta_, theta_a, rtol=0, atol=1e-12)
    assert a.theta_norm[-1] == pytest.approx(float(np.linalg.norm(theta_a)), rel=1e-12)
    assert b.theta_norm[-1] == pytest.approx(float(np.linalg.norm(theta_a)), rel=1e-12)


def test_auto_runs_compiled_and_records_it(tmp_path: Path) -> None:
    from mrafsc.cli import main

    assert main(["run", "case1", "--quick", "--out", str(tmp_path)]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["engine"] == "compiled" and m["engine_reason"] == ""
    assert main(["run", "case1", "--quick", "--engine", "python", "--out", str(tmp_path / "py")]) == 0
    mp = json.loads((tmp_path / "py" / "metrics.json").read_text())
    assert mp["engine"] == "python" and "requested" in mp["engine_reason"]
    assert mp["rms_error_deg"] == pytest.approx(m["rms_error_deg"], rel=1e-9)


def test_simulation_table_selects_the_engine() -> None:
    sc = _scenario("case1", 0.5, simulation={"engine": "python"})
    assert sc.run().meta["engine"] == "python"
    with pytest.raises(ValueError, match="'engine'.*'auto', 'compiled', 'python'"):
        _scenario("case1", 0.5, simulation={"engine": "numba"})


def test_auto_falls_back_naming_the_component_and_compiled_refuses() -> None:
    disturbed = _scenario("case1", 0.5, plant={"disturbance": {"amplitude": [1.0, 0.0, 0.0], "omega": 2.0}})
    res = disturbed.run()
    assert res.meta["engine"] == "python" and "disturbance" in res.meta["engine_reason"]
    with pytest.raises(ValueError, match="compiled.*disturbance"):
        disturbed.run(engine="compiled")
    faulty = _scenario("case1", 0.5, faults={"spikes": {"times": [0.2], "magnitude": 0.1}})
    assert "faults" in faulty.run().meta["engine_reason"]
    sc = _scenario("case1", 0.5)
    pd = PD(PDParams(n_joints=3, kp=10.0, kd=1.0), dt=sc.simulation.dt)
    assert compiled_support(sc.plant, pd, sc.trajectory, sc.encoder, ()) == ""  # the PD has a compiled form

    class Gravity:
        """A user's gravity model, written in Python: the compiled PD cannot call it."""

        def gravity(self, q):
            return np.zeros(3)

    pd = PD(PDParams(n_joints=3, kp=10.0, kd=1.0, torque_constant=1.0), dt=sc.simulation.dt, gravity_model=Gravity())
    why = compiled_support(sc.plant, pd, sc.trajectory, sc.encoder, ())
    assert "PD" in why and "Gravity" in why

    class Ramp:
        """A user's trajectory, written in Python."""

        n_joints = 3

        def sample(self, t):
            return Sinusoid.paper(1.0).sample(t)

        def sample_many(self, t):
            return Sinusoid.paper(1.0).sample_many(t)

        def to_dict(self):
            return {"kind": "ramp"}

    why = compiled_support(sc.plant, sc.controller, Shifted(Ramp(), np.zeros(3)), sc.encoder, ())
    assert "Shifted" in why
    res = simulate(sc.plant, sc.controller, Ramp(), SimulationConfig(duration=0.2, transient=0.05))
    assert res.meta["engine"] == "python" and "Ramp" in res.meta["engine_reason"]


def test_a_plant_that_steps_itself_runs_on_the_python_engine() -> None:
    sc = _scenario("case1", 1.0, sensor={"enabled": False})

    class Stepper:
        """The PUMA 560 advanced by the simulator's own RK4 over one period, as an external engine would."""

        def __init__(self, arm, substeps):
            self.arm, self.sub = arm, substeps
            for k in ("n_joints", "joint_names", "voltage_limit", "q_lower", "q_upper"):
                setattr(self, k, getattr(arm, k))

        def advance(self, t, x, volts, period):
            from mrafsc.simulation import rk4_step

            h = period / self.sub
            for i in range(self.sub):
                x = rk4_step(self.arm.derivatives, t + i * h, x, volts, h)
            return x

        def joint_torque(self, t, x, volts):
            return self.arm.joint_torque(t, x, volts)

        def forward_kinematics(self, q):
            return self.arm.forward_kinematics(q)

        def mass_matrix(self, q):
            return self.arm.mass_matrix(q)

    ref = sc.run(engine="compiled")
    res = simulate(Stepper(sc.plant, 5), sc.controller, sc.trajectory, sc.simulation)
    assert res.meta["engine"] == "python" and "Stepper" in res.meta["engine_reason"]
    assert float(np.max(np.abs(res.q - ref.q))) <= 1e-9


@pytest.mark.parametrize(
    "controller",
    [
        {"kind": "pd", "gravity_compensation": True},
        {"kind": "computed_torque", "friction_feedforward": True, "ki": 200.0, "velocity_filter": 0.005},
        {"kind": "smc"},
    ],
    ids=["pd_gravity", "computed_torque", "smc"],
)
def test_engines_agree_on_the_baselines(controller: dict) -> None:
    """Bit for bit: both engines run the baseline's one compiled step (quantizing encoder on)."""
    sc = _scenario("case1", 3.0, plant={"payload_mass": 2.0, "payload_attach_time": 1.0})
    src = {k: v for k, v in sc.source.items() if k != "variants"}
    sc = scenario_from_dict({**src, "controller": controller})
    a, b = _both(sc)
    assert a.meta["engine"] == "compiled"
    _agree(a, b, tol=0.0)
    for name, x in a.arrays().items():
        np.testing.assert_array_equal(getattr(b, name), x, err_msg=name)
    assert a.theta is None and b.theta is None and a.theta_final is None


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_an_interrupt_keeps_what_was_simulated(engine: str, monkeypatch) -> None:
    """Ctrl-C (here SIGINT sent by a SIGALRM handler) during a long run: the run stops
    between two stretches of its loop and hands back the record so far, equal to the same rows of
    an uninterrupted run."""
    import signal

    from mrafsc.errors import SimulationInterrupted
    from mrafsc.simulation import engines

    monkeypatch.setattr(engines, "CHUNK_STEPS", 200)
    duration = 1500.0 if engine == "compiled" else 60.0
    sc = _scenario("case1", duration, sensor={"noise_std": 1e-4})
    full = _scenario("case1", 2.0, sensor={"noise_std": 1e-4}).run(engine=engine)

    def interrupt(signum, frame):
        signal.raise_signal(signal.SIGINT)  # what Ctrl-C sends, to whatever handles it now

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(SimulationInterrupted) as caught:
            sc.run(engine=engine)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    part = caught.value.result
    assert isinstance(caught.value, KeyboardInterrupt)
    assert part.meta["interrupted"] is True and part.meta["engine"] == engine
    rows = part.t.size
    assert full.t.size < rows < duration * 200
    k = full.t.size
    for name in ("q", "q_meas", "volts", "theta_norm"):
        np.testing.assert_array_equal(getattr(part, name)[:k], getattr(full, name), err_msg=name)
    assert np.all(np.isfinite(part.q))


def test_the_first_use_stage_says_what_it_compiles_and_how_long_it_took(monkeypatch, capsys) -> None:
    """With the kernels not cached, the stage announces the compilation and its expected time before
    the work and its duration after; with them cached it says nothing."""
    from mrafsc.simulation import kernels

    ran = []
    monkeypatch.setattr(kernels, "kernels_cached", lambda: False)
    kernels.first_use_stage(lambda: ran.append(1), what="mrafsc run")
    err = capsys.readouterr().err.splitlines()
    assert ran == [1] and len(err) == 2
    assert err[0].startswith("mrafsc run: compiling the simulation kernels") and kernels.FIRST_USE in err[0]
    assert err[1].startswith("mrafsc run: kernels compiled in")
    monkeypatch.setattr(kernels, "kernels_cached", lambda: True)
    kernels.first_use_stage(lambda: ran.append(2), what="mrafsc run")
    assert ran == [1, 2] and capsys.readouterr().err == ""
