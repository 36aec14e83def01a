"""Iterative learning control (ILC) and repetitive control (RC) of sampled commands, with
the gait adaptations of Longman and Mombaur ("Investigating the Use of Iterative Learning
Control and Repetitive Control to Implement Periodic Gaits", Fast Motions in Biomechanics
and Robotics, 2006, Sects. 3 and 9).

* :func:`ilc_update`: ``u_j(kT) = u_{j-1}(kT) + psi e_{j-1}((k+1)T)`` (eq. 4), optionally
  with a zero-phase low-pass cutoff ``F`` of the learning, ``u_j = F[u_{j-1} + L e_{j-1}]``
  (eq. 6); :func:`zero_phase_lowpass` builds ``F`` (a Butterworth filter run forwards and
  backwards with :func:`scipy.signal.filtfilt`, so it adds no phase).
* :func:`ilc_stability`: for a linear plant given by its Markov parameters (pulse
  response) ``p_1, p_2, ...``, the lifted error map ``e_j = (I - psi P) e_{j-1}``: its
  spectral radius ``|1 - psi p_1|`` (convergence: the chapter's "almost always stable for
  sufficiently small gains") and the frequency-domain bound ``max_w |1 - psi e^{iw}
  P(e^{iw})|`` whose being below 1 gives monotone decay of the steady-state error
  components (the condition of the ILC literature the chapter cites, refs. [8, 21]).
* :func:`rc_gait_update`: the chapter's four RC laws for gaits (eqs. 32-42) on one cycle's
  samples, with the sample index reset at each touchdown and the previous cycle read at
  ``alpha k T`` (``alpha = T_cycle / T_ref``, eq. 36) by linear interpolation.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.signal

from eigengait.errors import ModelError

LAWS = (1, 2, 3, 4)


def _lead(e: np.ndarray) -> np.ndarray:
    """``e((k+1)T)`` for ``k = 0..N-1`` (the last sample held): the one-step delay through
    the feedback loop (eq. 4)."""
    return np.concatenate([e[1:], e[-1:]])


def ilc_update(
    u_prev, e_prev, *, psi: float, lowpass: Callable[[np.ndarray], np.ndarray] | None = None
) -> np.ndarray:
    """The next repetition's command (eq. 4; with ``lowpass``, eq. 6 with ``L = psi``
    shifted by one step). ``u_prev``, ``e_prev``: shape ``(N,)`` or ``(N, n_joints)``
    (decentralised: each column learns on its own)."""
    u, e = np.asarray(u_prev, float), np.asarray(e_prev, float)
    if u.shape != e.shape or u.shape[0] < 2:
        raise ModelError(
            f"ilc_update: u and e need the same shape (N >= 2), got {u.shape}, {e.shape}"
        )
    new = u + psi * _lead(e)
    return new if lowpass is None else lowpass(new)


def zero_phase_lowpass(cutoff: float, sample_rate: float, *, order: int = 4):
    """A zero-phase Butterworth low-pass filter ``F`` (cutoff [Hz] below the Nyquist
    frequency ``sample_rate / 2``) acting along axis 0."""
    if not (0 < cutoff < sample_rate / 2):
        raise ModelError(
            f"zero_phase_lowpass: need 0 < cutoff < sample_rate / 2, got {cutoff}, {sample_rate}"
        )
    b, a = scipy.signal.butter(order, cutoff, fs=sample_rate)

    def lowpass(x: np.ndarray) -> np.ndarray:
        return scipy.signal.filtfilt(b, a, np.asarray(x, float), axis=0)

    return lowpass


def ilc_stability(markov, psi: float, *, n_freq: int = 2048) -> tuple[float, float]:
    """``(spectral radius, frequency bound)`` of the ILC law of eq. 4 on a linear plant
    with Markov parameters ``markov = (p_1, p_2, ...)`` (``y(k) = sum_i p_i u(k - i)``).
    The spectral radius of ``I - psi P`` (``P`` lower-triangular Toeplitz) is ``|1 - psi
    p_1|``; the bound is ``max_w |1 - psi e^{iw} P(e^{iw})|``."""
    h = np.asarray(markov, float).ravel()
    if h.size < 1 or h[0] == 0:
        raise ModelError("ilc_stability: markov must start with a nonzero p_1")
    rho = abs(1 - psi * h[0])
    w = np.linspace(0, math.pi, n_freq)
    # e^{iw} P(e^{iw}) = sum_i p_i e^{-i w (i - 1)}: the transfer with the one-step lead
    zP = np.exp(-1j * np.outer(w, np.arange(h.size))) @ h
    return float(rho), float(np.abs(1 - psi * zP).max())


def _at_scaled_time(y_prev: np.ndarray, alpha: float, n: int) -> np.ndarray:
    """``y_{j-1}(alpha k T)`` for ``k = 0..n-1`` by linear interpolation in the previous
    cycle's samples (held beyond its end)."""
    k_prev = np.arange(y_prev.shape[0])
    k = alpha * np.arange(n)
    if y_prev.ndim == 1:
        return np.interp(k, k_prev, y_prev)
    return np.stack([np.interp(k, k_prev, col) for col in y_prev.T], axis=1)


def rc_gait_update(
    command,
    output,
    desired,
    *,
    law: int,
    alpha: float,
    psi1: float = 0.1,
    psi2: float | None = None,
    output_rate=None,
    desired_rate=None,
) -> np.ndarray:
    """The next cycle's command ``y_C,j(kT)``, ``k = 0..N-1`` (``N`` samples of the
    reference cycle, the index reset at touchdown), from the previous cycle's command
    ``y_C,j-1`` and output ``y_j-1`` (their own sample counts, the same sample time ``T``)
    and the reference ``y_D`` (``N`` samples); ``alpha = T_cycle,j-1 / T_ref`` (eq. 36).

    * law 1 (eq. 32): ``y_C,j-1(kT) + psi1 e((k+1)T)``, ``e = y_D(kT) - y_j-1(kT)``;
    * law 2 (eqs. 34-37): ``(y_C,j-1(alpha kT) + psi1 e((k+1)T)) / sqrt(alpha)`` with
      ``e = y_D(kT) - y_j-1(alpha kT)``;
    * law 3 (eqs. 38-40): ``y_C,j-1(alpha kT) + psi1 e + psi2 e_vel`` (``psi2`` default
      0.01), ``e_vel = y_D'(kT) - y_j-1'(alpha kT)``;
    * law 4 (eq. 42): law 3 with ``psi2 (1 - alpha)^2`` (``psi2`` default 8.0). Eq. 42 as
      printed repeats ``e_pos`` in its last term; the text calls it the velocity term of
      law 3 with a factor in front, which is what is implemented.

    Laws 1 and 2 take ``psi2=None``; laws 3 and 4 need ``output_rate`` and
    ``desired_rate`` (the rates ``y'``, same shapes as ``output`` and ``desired``)."""
    if law not in LAWS:
        raise ModelError(f"rc_gait_update: law must be one of {LAWS}, got {law!r}")
    if not (math.isfinite(alpha) and alpha > 0):
        raise ModelError(f"rc_gait_update: alpha must be positive, got {alpha!r}")
    yc, y, yd = (np.asarray(a, float) for a in (command, output, desired))
    n = yd.shape[0]
    if law == 1:
        e = yd - _at_scaled_time(y, 1.0, n)
        return _at_scaled_time(yc, 1.0, n) + psi1 * _lead(e)
    e = yd - _at_scaled_time(y, alpha, n)
    base = _at_scaled_time(yc, alpha, n)
    if law == 2:
        return (base + psi1 * _lead(e)) / math.sqrt(alpha)
    if output_rate is None or desired_rate is None:
        raise ModelError(f"rc_gait_update: law {law} needs output_rate and desired_rate")
    e_vel = np.asarray(desired_rate, float) - _at_scaled_time(
        np.asarray(output_rate, float), alpha, n
    )
    gain = (
        (0.01 if psi2 is None else psi2)
        if law == 3
        else (8.0 if psi2 is None else psi2) * (1 - alpha) ** 2
    )
    return base + psi1 * _lead(e) + gain * _lead(e_vel)


__all__ = ["LAWS", "ilc_stability", "ilc_update", "rc_gait_update", "zero_phase_lowpass"]
