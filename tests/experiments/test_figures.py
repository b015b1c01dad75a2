"""Fig. 7 draws signed consequents of a named rule; the Phi sweep figure is written and readable."""

import numpy as np
import pytest

from mrafsc.experiments import figures
from mrafsc.fuzzy import RuleGrid


def test_fig7_rule_is_the_centre_of_the_paper_grid():
    grid = RuleGrid(n_inputs=3)
    assert np.array_equal(grid.centers[figures.FIG7_RULE], [0.0, 0.0, 0.0])  # (Z, Z, Z)


def test_fig7_draws_the_signed_consequents():
    class R:
        theta = np.zeros((4, 27, 3))

    R.theta[:, figures.FIG7_RULE, :] = [[-3.0, 1.0, 0.5]] * 4
    R.theta[:, 0, :] = 100.0  # another rule: not drawn
    y = figures._theta_centre_rule(R)
    assert y.shape == (4, 3) and y[0].tolist() == [-3.0, 1.0, 0.5]  # signed, not a norm
    R.theta = None
    with pytest.raises(ValueError, match="record_theta"):
        figures._theta_centre_rule(R)


def test_phi_sweep_figure(tmp_path):
    rows = [{"Phi": p, "rms_deg": 0.1 + p, "tv": 250 - 100 * p, "hf_max": 0.02} for p in (0.05, 0.1, 0.5, 1.0)]
    paths = figures.phi_sweep_figure({"law": "sign_fix", "rows": rows, "eq26": {"rms_deg": 0.1, "tv": 252.0}}, tmp_path)
    assert [p.name for p in paths] == ["phi_sweep.png", "phi_sweep.svg"]
    text = paths[1].read_text()
    assert "(deg)" in text and "(V/s)" in text and "Phi" in text
    assert figures.phi_sweep_figure({"rows": [{"Phi": 0.1, "diverged": "x"}]}, tmp_path) == []
