"""The velocity observer for quantized angles against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.controllers.observer import observer_gains, observer_update, velocity_response


@pytest.mark.parametrize("wT", [0.05, 0.3, 1.0])
def test_gains_put_the_three_poles_at_exp_minus_bandwidth_T(wT):
    T = 0.005
    l = observer_gains(np.array([wT / T]), T)[0]
    Phi = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    A = (np.eye(3) - np.outer(l, [1.0, 0.0, 0.0])) @ Phi
    # characteristic polynomial of the error dynamics against (z - p)^3
    np.testing.assert_allclose(np.poly(A), np.poly([np.exp(-wT)] * 3), atol=1e-12)


def test_a_wrong_b_is_absorbed_by_the_disturbance_state():
    # q = a t^2 / 2 with b u = 0.6 a: the velocity estimate still converges to a t (type-2 tracking
    # of a constant acceleration), the disturbance state to the missing 0.4 a
    T, a, b, u = 0.005, 2.0, 3.0, 0.4
    l = observer_gains(np.array([40.0]), T)
    z = np.zeros((1, 3))
    for k in range(1, 400):
        observer_update(z, 0, a * (k * T) ** 2 / 2, u, b, l, T)
    assert z[0, 1] == pytest.approx(a * 399 * T, rel=1e-9)
    assert z[0, 2] == pytest.approx(a - b * u, rel=1e-9)


def test_velocity_response_is_a_derivative_below_the_bandwidth_and_rolls_off_above():
    T, w_o = 0.005, 40.0
    th = np.array([0.2, 2.0]) * T  # 0.2 and 2 rad/s
    np.testing.assert_allclose(velocity_response(w_o, T, th), [0.2, 2.0], rtol=0.02)
    hi = np.array([2 * np.pi * 40.0 * T, np.pi])  # 40 Hz and Nyquist
    diff = np.abs(2 * np.sin(hi / 2)) / T  # the backward difference
    assert np.all(velocity_response(w_o, T, hi) < 0.1 * diff)  # 8 % at 40 Hz, 3 % at Nyquist
