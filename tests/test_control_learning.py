"""ILC / RC of sampled commands (Longman and Mombaur, eqs. 4-7 and 32-42): closed-form
checks on a linear discrete plant, the zero-phase filter, and the gait laws' time scaling."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from eigengait.control.learning import (
    ilc_stability,
    ilc_update,
    rc_gait_update,
    zero_phase_lowpass,
)
from eigengait.errors import ModelError

A, B = 0.8, 0.5  # y(k+1) = a y(k) + b u(k): Markov parameters p_i = b a^(i-1)


def _plant(u):
    _, y = scipy.signal.dlsim((np.array([B]), np.array([1.0, -A]), 1.0), u)
    return y.ravel()


def test_ilc_converges_at_the_predicted_rate():
    n = 60
    yd = np.sin(np.linspace(0, 2 * np.pi, n))
    yd[0] = 0.0  # y(0) = 0 is fixed by the initial condition
    u = yd.copy()
    psi = 1.0
    rho, bound = ilc_stability(B * A ** np.arange(n), psi)
    assert rho == pytest.approx(abs(1 - psi * B))
    errs = []
    for _ in range(40):
        e = yd - _plant(u)
        errs.append(np.abs(e[1:]).max())
        u = ilc_update(u, e, psi=psi)
    assert errs[-1] < 1e-4 * errs[0]  # converges (rho = 0.5 < 1)
    assert np.all(np.diff(errs[-10:]) < 0)
    assert bound > 1  # but this gain does not satisfy the monotone-decay bound


def test_a_gain_within_the_frequency_bound_decays_monotonically():
    n = 60
    yd = np.sin(np.linspace(0, 2 * np.pi, n))
    yd[0] = 0.0
    _, bound = ilc_stability(B * A ** np.arange(n), 0.3)
    assert bound < 1
    u, norms = yd.copy(), []
    for _ in range(30):
        e = yd - _plant(u)
        norms.append(np.linalg.norm(e[1:]))
        u = ilc_update(u, e, psi=0.3)
    assert np.all(np.diff(norms) < 0)


def test_frequency_bound_flags_a_too_large_gain():
    rho, bound = ilc_stability(B * A ** np.arange(200), 3.0)
    assert rho == pytest.approx(0.5) and bound > 1  # convergent, but not monotone


def test_zero_phase_filter_adds_no_lag():
    fs, t = 100.0, np.arange(0, 4, 0.01)
    x = np.sin(2 * np.pi * 1.0 * t) + 0.3 * np.sin(2 * np.pi * 30.0 * t)
    y = zero_phase_lowpass(5.0, fs)(x)
    core = slice(50, -50)
    np.testing.assert_allclose(y[core], np.sin(2 * np.pi * t)[core], atol=2e-2)
    with pytest.raises(ModelError, match="cutoff"):
        zero_phase_lowpass(80.0, fs)


def test_law_1_is_eq_4_and_law_2_ignores_a_linearly_scaled_cycle():
    n, alpha = 50, 1.2
    k = np.arange(n)
    yd = np.sin(np.pi * k / n)
    yc = yd.copy()
    y_prev = np.sin(np.pi * np.arange(round(alpha * n)) / (alpha * n))  # slower cycle
    law1 = rc_gait_update(yc, y_prev[:n], yd, law=1, alpha=alpha)
    np.testing.assert_allclose(law1, ilc_update(yc, yd - y_prev[:n], psi=0.1))
    # "a linearly scaled slower or faster cycle would actually lead to an error of zero":
    # law 2 only rescales the command by c1 = 1/sqrt(alpha)
    law2 = rc_gait_update(yc, y_prev, yd, law=2, alpha=alpha)
    expect = np.interp(alpha * k, np.arange(n), yc) / np.sqrt(alpha)
    np.testing.assert_allclose(law2, expect, atol=2e-3)


def test_laws_3_and_4_velocity_terms():
    n, alpha = 40, 1.1
    yd, yd_rate = np.linspace(0, 1, n), np.ones(n)
    y, y_rate = np.linspace(0, 0.9, 44), np.full(44, 0.9)
    base = rc_gait_update(yd, y, yd, law=2, alpha=alpha) * np.sqrt(alpha)
    law3 = rc_gait_update(yd, y, yd, law=3, alpha=alpha, output_rate=y_rate, desired_rate=yd_rate)
    np.testing.assert_allclose(law3 - base, 0.01 * 0.1, atol=1e-12)
    law4 = rc_gait_update(yd, y, yd, law=4, alpha=alpha, output_rate=y_rate, desired_rate=yd_rate)
    np.testing.assert_allclose(law4 - base, 8.0 * (1 - alpha) ** 2 * 0.1, atol=1e-12)
    with pytest.raises(ModelError, match="needs output_rate"):
        rc_gait_update(yd, y, yd, law=3, alpha=alpha)
    with pytest.raises(ModelError, match="law must be"):
        rc_gait_update(yd, y, yd, law=5, alpha=alpha)
