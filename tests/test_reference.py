"""Reference model, Eqs. (12)-(13), exact discretization."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrafsc.reference import ReferenceModel


def test_feedforward_transient_matches_closed_form_double_pole():
    # Paper's model D(l) = l^2 + 40 l + 400 = (l + 20)^2. With r = D(l) q_d, eps = q_m - q_d obeys
    # eps'' + 40 eps' + 400 eps = 0: eps(t) = (eps0 + (deps0 + 20 eps0) t) exp(-20 t).
    T = 0.005
    rm = ReferenceModel(1, T)
    qd = lambda t: np.sin(8 * t)  # noqa: E731
    dqd = lambda t: 8 * np.cos(8 * t)  # noqa: E731
    z = rm.initial_state(np.array([0.3]), qd(0.0) * np.ones(1), dqd(0.0) * np.ones(1))
    eps0, deps0 = 0.3 - 0.0, 0.0 - 8.0
    for k in range(1, 60):
        z = rm.advance(z, np.array([qd((k - 1) * T)]))
        t = k * T
        qm, _ = rm.output(z, np.array([qd(t)]), np.array([dqd(t)]))
        exact = qd(t) + (eps0 + (deps0 + 20 * eps0) * t) * np.exp(-20 * t)
        assert qm[0] == pytest.approx(exact, abs=1e-12)


def test_filter_mode_step_response_is_exact_at_samples_and_has_unit_dc_gain():
    # Constant q_d = 1 held by the ZOH: q_m(t) = 1 - (1 + 20 t) exp(-20 t) exactly at the samples.
    T = 0.005
    rm = ReferenceModel(2, T, mode="filter")
    z = rm.initial_state(np.zeros(2), np.ones(2), np.zeros(2))
    for k in range(1, 400):
        z = rm.advance(z, np.ones(2))
        t = k * T
        qm, _ = rm.output(z, np.ones(2), np.zeros(2))
        assert qm == pytest.approx(np.full(2, 1 - (1 + 20 * t) * np.exp(-20 * t)), abs=1e-12)
    assert qm == pytest.approx(np.ones(2), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 1e4), st.floats(0.1, 300.0), st.floats(1e-4, 0.02))
def test_any_hurwitz_model_is_stable_in_discrete_time(a1, a2, T):
    rm = ReferenceModel(1, T, a1=a1, a2=a2)
    rho = np.max(np.abs(np.linalg.eigvals(rm.Ad[0])))
    assert rho < 1.0


@pytest.mark.parametrize(("a1", "a2"), [(-400.0, 40.0), (400.0, 0.0), (400.0, -40.0)])
def test_non_hurwitz_model_is_refused(a1, a2):
    with pytest.raises(ValueError, match="must be Hurwitz"):
        ReferenceModel(3, 0.005, a1=a1, a2=a2)


def test_bad_mode_and_period():
    with pytest.raises(ValueError, match="'mode' parameter of ReferenceModel must be one of"):
        ReferenceModel(3, 0.005, mode="ideal")
    with pytest.raises(ValueError, match="'dt' parameter of ReferenceModel must be > 0. Got -0.005"):
        ReferenceModel(3, -0.005)
    with pytest.raises(ValueError, match=r"'a1' parameter of ReferenceModel must have shape \(3,\)"):
        ReferenceModel(3, 0.005, a1=[400.0, 400.0])


@pytest.mark.parametrize("mode", ["feedforward", "filter"])
def test_compiled_model_equals_the_matrix_form(mode):
    # initial_state, output and advance run compiled kernels; the oracle is the textbook form:
    # z = [q0 - q_d, -qd_d] or [q0, 0], q_m = q_d + z or z, z+ = Ad z (+ Bd a1 q_d when filtering).
    rng = np.random.default_rng(4)
    n = 4
    rm = ReferenceModel(n, 0.005, a1=rng.uniform(50, 900, n), a2=rng.uniform(10, 80, n), mode=mode)
    ff = mode == "feedforward"
    for _ in range(20):
        q0, q_d, qd_d = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        z = rm.initial_state(q0, q_d, qd_d)
        ref = np.column_stack([q0 - q_d, -qd_d]) if ff else np.column_stack([q0, np.zeros(n)])
        np.testing.assert_array_equal(z, ref)
        z = rng.uniform(-1, 1, (n, 2))
        z_before = z.copy()
        q_m, qd_m = rm.output(z, q_d, qd_d)
        np.testing.assert_array_equal(q_m, q_d + z[:, 0] if ff else z[:, 0])
        np.testing.assert_array_equal(qd_m, qd_d + z[:, 1] if ff else z[:, 1])
        q_m[:] = np.nan  # the outputs are new arrays
        z_next = rm.advance(z, q_d)
        ref = np.einsum("jab,jb->ja", rm.Ad, z)
        if not ff:
            ref = ref + rm.Bd * (rm.a1 * q_d)[:, None]
        np.testing.assert_allclose(z_next, ref, rtol=1e-15, atol=1e-15)
        np.testing.assert_array_equal(z, z_before)  # advance returns a new state
