"""mrafsc.tune.margin: the bisection of the chattering margin."""

from __future__ import annotations

import numpy as np

from mrafsc.tune.margin import chattering_margin


def test_chattering_margin_bisects_a_threshold():
    """A synthetic loop that chatters above rho factor 2.5: the bisection brackets it."""

    def evaluate(table):
        k = 1.0 / np.asarray(table["scale"])[0]
        return {"hf": 0.9 if k > 2.5 else 0.01, "rms": 0.1 / k}

    m = chattering_margin(evaluate, {"scale": [1.0]}, k_max=8.0, steps=8)
    assert m["factor"] <= 2.5 < m["first_chattering"] and m["first_chattering"] / m["factor"] < 1.02
    assert chattering_margin(evaluate, {"scale": [0.2]})["chatters_at_1"]


def test_chattering_margin_stops_at_an_oscillation_too():
    """The same loop oscillating (not chattering) above a factor 1.8: the margin ends there."""

    def evaluate(table):
        k = 1.0 / np.asarray(table["scale"])[0]
        return {"hf": 0.01, "osc": 0.9 if k > 1.8 else 0.05, "rms": 0.1 / k}

    m = chattering_margin(evaluate, {"scale": [1.0]}, k_max=8.0, steps=8)
    assert m["factor"] <= 1.8 < m["first_chattering"] and m["osc_limit"] == 0.5
    assert all("osc" in e for e in m["evaluations"])
