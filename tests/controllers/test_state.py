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


@pytest.mark.parametrize(
    ("arrays", "match"),
    [
        ({}, "is empty"),  # an empty file
        ({"theta": np.zeros((0, 27, 3))}, r"'theta' must be a non-empty 2-D or 3-D array. Got shape \(0, 27, 3\)"),
        ({"theta_final": np.ones((27, 3)) * (1 + 1j)}, "'theta_final' must hold real numbers. Got dtype complex128"),
        ({"theta_final": np.full((27, 3), "x")}, "must hold real numbers. Got dtype <U1"),
        ({"theta_final": np.full((27, 3), np.nan)}, "'theta_final' must be finite. Got 81 NaN"),
        ({"theta_final": np.ones((27, 3), bool)}, "must hold real numbers. Got dtype bool"),
        ({"theta_final": np.ones(81)}, r"non-empty 2-D array. Got shape \(81,\)"),
        ("npy", r"is not an .npz file"),
        ("bomb", r"'theta_final' unpacks to 1.04e\+03 MiB; at most 256 MiB"),
    ],
)
def test_theta0_files_are_read_strictly_before_use(tmp_path, arrays, match):
    """Each answer is one line naming the file and the key; none is a traceback or accepted."""
    p = tmp_path / "theta0.npz"
    if arrays == "npy":
        np.save(tmp_path / "theta0.npy", np.zeros((27, 3)))
        p = tmp_path / "theta0.npy"
    elif arrays == "bomb":  # a forged size in the zip directory: refused before anything is unpacked
        import zipfile

        with zipfile.ZipFile(p, "w") as z:
            z.writestr("theta_final.npy", b"")
        blob = bytearray(p.read_bytes())
        at = blob.rfind(b"PK\x01\x02")  # the central directory entry: uncompressed size at +24
        blob[at + 24 : at + 28] = (2**30 + 2**24).to_bytes(4, "little")
        p.write_bytes(bytes(blob))
    elif arrays:
        np.savez(p, **arrays)
    else:
        p.write_bytes(b"")
    with pytest.raises(ValueError, match=match) as err:
        scenario_from_dict(_scenario({"theta0": str(p)}))
    msg = str(err.value)
    assert msg.startswith("[controller]") and str(p) in msg and "\n" not in msg
