"""The spread set: fixed, small, and below one encoder count of jitter."""

import numpy as np
import pytest

from mrafsc.experiments.perturbations import ETA_STEP, HOME_STEP, JITTER_STD, perturbations
from mrafsc.experiments.variants import load_case
from mrafsc.plants import Puma560


def test_the_set_is_fixed_and_named():
    ps = perturbations()
    assert len(ps) == 10 and len({p.name for p in ps}) == 10
    assert perturbations() == ps  # nothing random at run time
    assert [p.name for p in perturbations(quick=True)] == ["jitter_seed1", "home_+++", "eta_up"]
    assert ETA_STEP**2 == pytest.approx(10**0.25)  # two of them make one quarter-decade grid step


def test_overrides():
    c1 = load_case("case1")
    by = {p.name: p for p in perturbations()}
    assert by["jitter_seed3"].overrides(c1.base) == {"simulation": {"seed": 3}, "sensor": {"noise_std": JITTER_STD}}
    home = by["home_+-+"].overrides(c1.base)["trajectory"]["home"]
    assert np.allclose(home, np.array([0.0, 0.5, -0.5]) + HOME_STEP * np.array([1, -1, 1]))
    assert by["eta_down"].overrides(c1.base) == {} and by["eta_down"].eta_factor == 1 / ETA_STEP


def test_the_jitter_is_below_one_encoder_count_on_every_joint():
    # one count on the joint side is 2 pi / (4000 G) with the PUMA 560's gear ratios
    g = np.abs(np.asarray(Puma560().drives.gear_ratio))
    count = 2 * np.pi / (4000 * g)
    assert np.all(JITTER_STD < count)
