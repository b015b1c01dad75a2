"""The compiled forms of the baselines against their NumPy oracles, and the protocol itself.

Each baseline's law is written once, as compiled kernels that both its Python ``step`` and the
compiled closed loop call. The reference is ``tests/oracles.py``'s NumPy restatement of each law
(Pinocchio's mass matrix and bias for the model terms, the drives' NumPy friction), fed the
measurements and references of a recorded 12 s case-1 run, with sensor faults and a non-finite
reference inserted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mrafsc
from mrafsc.config import load_scenario, scenario_from_dict
from mrafsc.controllers import MRAFSC, PD, ComputedTorque, SlidingModeController
from mrafsc.controllers.base import CompiledController, CompiledForm, ReferenceSample
from mrafsc.errors import NoCompiledForm
from oracles import OracleBaseline

CASE1 = Path(mrafsc.__file__).parent / "experiments" / "cases" / "case1.toml"

VARIANTS = {
    "pd": ("pd", {"kind": "pd"}),
    "pd_gravity": ("pd", {"kind": "pd", "gravity_compensation": True, "velocity_filter": 0.01}),
    "ct_drives_integral": ("ct", {"kind": "computed_torque", "friction_feedforward": True, "ki": 200.0}),
    "ct_friction_params": (
        "ct",
        {"kind": "computed_torque", "viscous_friction": 0.3, "coulomb_friction": 2.0, "velocity_filter": 0.005},
    ),
    "ct_payload_model": ("ct", {"kind": "computed_torque", "model_payload_mass": 3.0}),
    "smc_model": ("smc", {"kind": "smc"}),
    "smc_no_model": ("smc", {"kind": "smc", "use_model": False, "kd": 0.5}),
}


def _scenario(controller: dict, duration: float = 12.0):
    base = load_scenario(CASE1).source
    src = {k: v for k, v in base.items() if k != "variants"}
    src["controller"] = controller
    src["simulation"] = {
        **src["simulation"],
        "duration": duration,
        "transient": min(2.0, duration / 2),
        "record_every": 1,
    }
    return scenario_from_dict(src)


def _oracle(kind: str, ctrl):
    model = getattr(ctrl, "model", None) if kind != "pd" else ctrl.gravity_model
    return OracleBaseline(kind, ctrl.params, ctrl.dt, model=model, friction=getattr(ctrl, "friction_model", None))


def _faulty_inputs(res, traj):
    """The run's measurements and references, with three sensor faults and one bad reference."""
    qs = res.q_meas.copy()
    refs = [_ref(traj, t) for t in res.t]
    for k in (100, 101, 102, 900):
        qs[k, k % 3] = np.nan
    refs[1500] = refs[1500].copy()
    refs[1500][2, 1] = np.inf
    return qs, refs


def _ref(traj, t):
    r = traj.sample(t)
    return np.array([r.q, r.qd, r.qdd])


@pytest.mark.parametrize("name", list(VARIANTS))
def test_baseline_kernel_equals_its_numpy_oracle(name):
    kind, table = VARIANTS[name]
    sc = _scenario(table)
    res = sc.run(engine="compiled")
    assert res.meta["engine"] == "compiled"
    # the compiled closed loop's commands, replayed through the oracle on the same measurements
    oracle = _oracle(kind, sc.controller)
    u_oracle = np.array([oracle.step(q, _ref(sc.trajectory, t)) for q, t in zip(res.q_meas, res.t, strict=True)])
    np.testing.assert_allclose(res.volts, u_oracle, rtol=0, atol=1e-12)
    assert np.ptp(res.volts) > 1.0  # the law was exercised, not idle at zero
    # the Python step (the same kernel) and the oracle on inputs with faults
    qs, refs = _faulty_inputs(res, sc.trajectory)
    ctrl = sc.controller
    ctrl.reset()
    oracle = _oracle(kind, ctrl)
    for k, (q, r) in enumerate(zip(qs, refs, strict=True)):
        u = ctrl.step(res.t[k], q, ReferenceSample(q=r[0], qd=r[1], qdd=r[2]))
        np.testing.assert_allclose(u, oracle.step(q, r), rtol=0, atol=1e-12, err_msg=f"step {k}")
    assert ctrl.n_faults_ == oracle.n_faults == 5


class _PythonModel:
    """The plant's rigid body behind Python methods: the compiled step cannot call it."""

    def __init__(self, plant):
        self.plant, self.n_joints = plant, plant.n_joints

    def mass_matrix(self, q):
        return self.plant.mass_matrix(q)

    def bias(self, q, qd):
        return self.plant.bias(q, qd)

    def gravity(self, q):
        return self.plant.gravity(q)


def test_a_python_model_runs_the_same_law_between_the_kernels_phases():
    sc = _scenario({"kind": "computed_torque", "friction_feedforward": True, "ki": 200.0}, duration=2.0)
    c = sc.controller
    py = ComputedTorque(c.params, _PythonModel(sc.plant), dt=c.dt, friction_model=c.friction_model)
    with pytest.raises(NoCompiledForm, match="_PythonModel"):
        py.compiled_form()
    res = sc.run(engine="compiled")
    oracle = _oracle("ct", py)
    for k, t in enumerate(res.t):
        r = _ref(sc.trajectory, t)
        u = py.step(t, res.q_meas[k], ReferenceSample(q=r[0], qd=r[1], qdd=r[2]))
        np.testing.assert_allclose(u, res.volts[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(u, oracle.step(res.q_meas[k], r), rtol=0, atol=1e-12)
    pd = PD(_scenario({"kind": "pd"}, duration=1.0).controller.params, dt=c.dt, gravity_model=_PythonModel(sc.plant))
    with pytest.raises(NoCompiledForm, match="gravity_model _PythonModel"):
        pd.compiled_form()
    assert isinstance(PD(pd.params, dt=c.dt, gravity_model=sc.plant).compiled_form(), CompiledForm)


def test_every_shipped_controller_declares_its_compiled_form():
    for table in ({"kind": "mrafsc"}, {"kind": "siso"}, *(t for _, t in VARIANTS.values())):
        ctrl = _scenario(table, duration=1.0).controller
        assert isinstance(ctrl, CompiledController)
        form = ctrl.compiled_form()
        S = form.state
        n = ctrl.n_joints
        assert S.u.shape == S.q_m.shape == S.s.shape == (n,) and S.theta.shape[0] == n
        assert isinstance(ctrl, (MRAFSC, PD, ComputedTorque, SlidingModeController))


def test_the_documented_controller_of_ones_own_runs_compiled_and_equals_the_python_engine(tmp_path):
    """docs/compiled-form.md's PI controller, as a user writes it (a module file of their own): the
    compiled engine runs it, and both engines compute the same numbers (its step is the one kernel)."""
    import re
    import runpy

    text = (Path(mrafsc.__file__).parents[2] / "docs" / "compiled-form.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert len(blocks) == 2
    run = blocks[1].replace('"src/mrafsc/experiments/cases/case1.toml"', repr(str(CASE1)))
    module = tmp_path / "my_pi.py"
    module.write_text(blocks[0] + "\n" + run)
    ns = runpy.run_path(str(module))
    assert ns["result"].meta["engine"] == "compiled"
    sc = _scenario({"kind": "pd"}, duration=2.0)
    from mrafsc.simulation import simulate

    pi = ns["PI"](3, sc.simulation.dt, kp=40.0, ki=20.0)
    a = simulate(sc.plant, pi, sc.trajectory, sc.simulation, encoder=sc.encoder, engine="compiled")
    b = simulate(sc.plant, pi, sc.trajectory, sc.simulation, encoder=sc.encoder, engine="python")
    for name, x in a.arrays().items():
        np.testing.assert_array_equal(getattr(b, name), x, err_msg=name)
    assert np.max(np.abs(a.volts)) > 1.0
    # the loop specialized on the user's types stays out of mrafsc's disk cache: its index would
    # name the user's module, and a process that cannot import it could not read the index
    from mrafsc._jit import cache_dir

    assert not [p for p in cache_dir().rglob("*.nbi") if b"<run_path>" in p.read_bytes() or b"my_pi" in p.read_bytes()]
