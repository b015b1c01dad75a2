"""Warm start: saved consequents, theta0 from a state or a result file, through a scenario."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.config import scenario_from_dict
from mrafsc.controllers.mrafsc import MRAFSC, MRAFSCParams
from mrafsc.controllers.state import load_theta0


def _scenario(controller, duration=0.5):
    return {
        "simulation": {"duration": duration, "control_rate": 200.0, "substeps": 5, "transient": 0.1},
        "plant": {"model": "puma560"},
        "controller": {"kind": "mrafsc", "scale": 0.3, **controller},
        "trajectory": {"kind": "sine", "amplitude": [0.3] * 3, "omega": [2.0] * 3, "offset": [0.0, 0.5, -0.5]},
    }


def test_save_and_load_state_round_trip(tmp_path):
    ctrl = MRAFSC(MRAFSCParams(n_joints=2, form="siso", eta=7.0), dt=0.004)
    theta = np.linspace(-1.0, 1.0, 6).reshape(3, 2)
    ctrl.reset(theta0=theta)
    path = ctrl.save_state(tmp_path / "state")
    assert path.suffix == ".npz"
    back = MRAFSC.load_state(path)
    assert back.dt == 0.004 and back.params.form == "siso"
    np.testing.assert_allclose(back.params.eta, 7.0)
    np.testing.assert_array_equal(back.theta_, theta)
    back.reset()  # the saved consequents survive a reset
    np.testing.assert_array_equal(back.theta_, theta)
    np.testing.assert_array_equal(load_theta0(path, n_rules=3, n_joints=2), theta)
    with pytest.raises(ValueError, match=r"shape \(3, 2\).*needs \(9, 2\)"):
        load_theta0(path, n_rules=9, n_joints=2)


def test_theta0_from_an_earlier_result_through_the_scenario(tmp_path):
    first = scenario_from_dict(_scenario({})).run()
    assert first.theta_final.shape == (27, 3) and np.any(first.theta_final != 0)
    first.save(tmp_path / "result.npz")
    (tmp_path / "s").mkdir()
    data = _scenario({"theta0": "../result.npz"})
    sc = scenario_from_dict(data, base_dir=tmp_path / "s")
    np.testing.assert_array_equal(sc.controller.theta0, first.theta_final)
    warm = sc.run()
    # the run starts from the saved consequents (simulate's reset keeps them)
    assert warm.theta_norm[0] > 0.5 * np.linalg.norm(first.theta_final)
    assert warm.meta["theta0"].endswith("result.npz")


def test_theta0_errors_name_the_key(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"\[controller\].*theta0"):
        scenario_from_dict(_scenario({"theta0": str(tmp_path / "missing.npz")}))
    np.savez(tmp_path / "bad.npz", other=np.zeros(3))
    with pytest.raises(ValueError, match="holds no consequents"):
        scenario_from_dict(_scenario({"theta0": str(tmp_path / "bad.npz")}))
    with pytest.raises(TypeError, match=r"\[controller\] The 'theta0' parameter.*must be a string"):
        scenario_from_dict(_scenario({"theta0": 3}))
