"""The fixed points printed in the modal matching paper (Lakatos and Albu-Schaeffer, RA-L
2016, captions of Figs. 8 and 9) and our closed-loop fixed point in the same coordinates.

The captions print ``chi*`` with eight entries and no legend. READING (inferred, the paper
does not state it): ``chi = (x_b, z_b, q_hip, q_knee, xd_b, zd_b, qd_hip, qd_knee)``, the
state of the leg of Fig. 2 at the takeoff section with

* ``x_b``: horizontal hip position, ``0`` because the return map removes the translation
  (the section coordinate is measured from the hip at takeoff);
* ``z_b``: vertical hip position from an unprinted datum; ``-0.02 m`` fits the hip 2 cm
  below its height with the leg stretched (our reading of the datum, an ASSUMPTION);
* ``q_hip``: thigh angle from the downward vertical, positive backward (the trunk does not
  rotate, so this is the hip angle), the sign convention of :mod:`eigengait.robots.
  jumping_leg`;
* ``q_knee``: the knee angle *relative* to the thigh (``q2 - q1`` in the jumping leg's
  absolute angles); the paper's leg bends it negatively (knee behind the leg axis), ours
  positively (knee in front, the leg of Stratmann et al. 2017): a mirrored knee;
* ``xd_b, zd_b``: hip velocity [m/s]; ``qd_hip, qd_knee``: joint rates [rad/s].

The reading is checked quantitatively by :func:`check_reading`: with the foot on the
ground at takeoff the hip velocity is ``(dq_b/dq_j) qd_j``, so the joint entries alone
predict the *direction* of the hip velocity (the segment length cancels); with the
relative knee it agrees with ``atan2(xd_b, zd_b)`` of the printed entries to 0.03 rad
(Fig. 8) and 0.01 rad (Fig. 9), with an absolute knee angle it misses by 0.18-0.19 rad.
The magnitude then implies a segment length of about 0.089 m (the jumping leg: 0.08 m).

What ``chi*`` fixes of the paper's simulation (used by :mod:`eigengait.papers.
modal_matching`, :data:`PAPER_SETTINGS`): the *desired takeoff angle*, because the
repetitive law ``beta(l+1) = beta(l) - k_alpha (alpha_TO - alpha_TO_des)`` is at a fixed
point only with ``alpha_TO = alpha_TO_des``, so ``alpha_TO_des = atan2(0.64, 1.41) = 0.426
rad`` (from the vertical, forward); and the *knee direction*, bent behind the leg axis
(``q_knee = -0.89`` relative). Everything else the fixed point depends on is not printed:
segment lengths, masses and inertias, the joint stiffness (section VI names only "a
system as depicted in Fig. 2"), the gains ``k_alpha``, ``k_y``, the push-off threshold
``eps_tau_n`` and switching amplitude ``theta_hat`` (eq. 23), the flight leg placement
and the nullspace configuration ``z_des`` of eq. 17; footnote 4 names only the solver and
the compliant contact model of [24] (we use rigid contact). So the entries of ``chi*`` are
compared one by one (:func:`~eigengait.papers.modal_matching.modal_jumping_repro`), and
the differences are findings with these causes. :func:`structure` keeps the features
that do not depend on the digits.

A finding on the captions themselves: Fig. 8 gives ``atan2(xd_b, zd_b) = 0.426 rad``,
Fig. 9 ``0.439 rad``. An integral repetitive law regulates the takeoff angle to the same
desired value whatever the controller's model error, so the two should agree to the
rounding of the entries (+-0.004 rad); they differ by 0.012 rad. The paper's measured
``alpha_TO`` is "predicted based on the joint velocity just before the takeoff" (section
V-B); on compliant ground that differs from the hip velocity at the section, which may be
the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait.control.modal_jumping_model import stance_leg_model
from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem

#: name, unit, meaning of the entries of ``chi`` (our reading of the captions).
PAPER_COORDINATES = (
    ("x_b", "m", "horizontal hip position (0: translation removed at the section)"),
    ("z_b", "m", "vertical hip position, from the stretched-leg height (assumed datum)"),
    ("q_hip", "rad", "thigh angle from the downward vertical, backward +"),
    ("q_knee", "rad", "knee angle relative to the thigh"),
    ("xd_b", "m/s", "horizontal hip velocity"),
    ("zd_b", "m/s", "vertical hip velocity"),
    ("qd_hip", "rad/s", "hip rate"),
    ("qd_knee", "rad/s", "knee rate"),
)
#: ``chi*`` as printed: Fig. 8 (nominal controller model) and Fig. 9 (controller model
#: stiffness and trunk inertia off by 10 %, alternating signs).
PAPER_FIXED_POINTS = {
    "Fig. 8": (0.0, -0.02, 0.77, -0.89, 0.64, 1.41, -19.55, 40.48),
    "Fig. 9": (0.0, -0.02, 0.78, -0.90, 0.68, 1.45, -19.68, 41.34),
}


def to_paper_coordinates(state: Mapping[str, float], system: HybridSystem) -> np.ndarray:
    """A takeoff state of the jumping leg (or its closed loop; names -> values) in the
    paper's coordinates (:data:`PAPER_COORDINATES`): ``x_b`` measured from the hip at
    the section (0), ``z_b = x_b2 - (l_1 + l_2)``, ``q_knee = q2 - q1``."""
    need = ("x_b2", "q1", "q2", "x_b1d", "x_b2d", "q1d", "q2d")
    missing = [n for n in need if n not in state]
    if missing:
        raise ModelError(f"to_paper_coordinates: the state lacks {missing}")
    p = dict(zip(system.parameter_names, system.parameter_vector(), strict=True))
    s = {n: float(state[n]) for n in need}
    return np.array(
        [
            0.0,
            s["x_b2"] - (p["l_1"] + p["l_2"]),
            s["q1"],
            s["q2"] - s["q1"],
            s["x_b1d"],
            s["x_b2d"],
            s["q1d"],
            s["q2d"] - s["q1d"],
        ]
    )


@dataclass(frozen=True)
class ReadingCheck:
    """What the joint entries of a printed ``chi`` imply on our leg's kinematics.

    ``velocity_angle``: ``atan2(xd_b, zd_b)`` of the printed velocity;
    ``joint_velocity_angle``: the direction of ``(dq_b/dq_j) qd_j`` with the relative
    knee reading; ``absolute_reading_angle``: the same if ``q_knee`` were an absolute
    shank angle; ``segment_length``: the equal segment length that gives the printed
    speed; ``hip_height``: the hip above the foot with that length.
    """

    velocity_angle: float
    joint_velocity_angle: float
    absolute_reading_angle: float
    segment_length: float
    hip_height: float


def check_reading(chi, plant: HybridSystem) -> ReadingCheck:
    """Check the reading of ``chi`` (8 entries) with the stance kinematics of ``plant``
    (the jumping leg; its segments must be of equal length so that the direction does
    not depend on the length)."""
    chi = np.asarray(chi, dtype=float).ravel()
    if chi.size != len(PAPER_COORDINATES):
        raise ModelError(f"chi must have {len(PAPER_COORDINATES)} entries, got {chi.size}")
    p = dict(zip(plant.parameter_names, plant.parameter_vector(), strict=True))
    if p["l_1"] != p["l_2"]:
        raise ModelError("check_reading needs equal segment lengths l_1 = l_2")
    model = stance_leg_model(plant)
    qd = ca.SX.sym("qd", 2)
    # the leg vector is foot - hip symbolically; x_b1, x_b2 cancel only numerically
    hip_v = ca.Function(
        "hip_v", [plant.x, qd, plant.p], [model.base_jacobian @ qd, model.leg]
    ).expand()
    names = plant.state_names
    _, _, hip, knee, xd, zd, hipd, kneed = chi

    def direction(q, rates):
        x = np.zeros(len(names))
        x[names.index("q1")], x[names.index("q2")] = q
        v, leg = (np.array(a).ravel() for a in hip_v(x, rates, plant.parameter_vector()))
        return v, leg

    v_rel, leg = direction([hip, hip + knee], [hipd, hipd + kneed])
    v_abs, _ = direction([hip, knee], [hipd, kneed])
    scale = np.hypot(xd, zd) / np.linalg.norm(v_rel)
    return ReadingCheck(
        velocity_angle=float(np.arctan2(xd, zd)),
        joint_velocity_angle=float(np.arctan2(v_rel[0], v_rel[1])),
        absolute_reading_angle=float(np.arctan2(v_abs[0], v_abs[1])),
        segment_length=float(p["l_1"] * scale),
        hip_height=float(-leg[1] * scale),
    )


def takeoff_angle_of(chi) -> float:
    """``atan2(xd_b, zd_b)`` of a fixed point in the paper's coordinates [rad]."""
    chi = np.asarray(chi, dtype=float).ravel()
    return float(np.arctan2(chi[4], chi[5]))


#: What the captions' ``chi*`` fixes of the paper's controller (see the module docstring):
#: the desired takeoff angle of Fig. 8's fixed point, and the knee bent behind the leg
#: axis by the caption's takeoff knee angle (the touchdown knee of a symmetric stance:
#: ASSUMPTION, the nullspace configuration of eq. 17 is not printed).
PAPER_SETTINGS = {
    "alpha_to_des": takeoff_angle_of(PAPER_FIXED_POINTS["Fig. 8"]),
    "knee_td": PAPER_FIXED_POINTS["Fig. 8"][3],
}


@dataclass(frozen=True)
class StanceSymmetry:
    """The last complete stance of a hopping run (touchdown to takeoff), for Fig. 5's
    "symmetric motion of the hip between TD and TO".

    ``offset_td``, ``offset_to``: hip minus foot position, horizontal [m] (a stance
    symmetric about the foot has ``offset_td = -offset_to``); ``asymmetry``:
    ``|offset_td + offset_to| / (|offset_td| + |offset_to|)`` (0 mirrored, 1 the hip on
    the same side of the foot at both events); ``velocity_td`` (before the impact),
    ``velocity_to``: hip velocity (x, z) [m/s]; ``duration`` [s] and ``pushoff_fraction``:
    when the push-off fired, as a fraction of the stance.
    """

    offset_td: float
    offset_to: float
    asymmetry: float
    velocity_td: tuple[float, float]
    velocity_to: tuple[float, float]
    duration: float
    pushoff_fraction: float


def stance_symmetry(traj) -> StanceSymmetry:
    """:class:`StanceSymmetry` of the last complete stance of ``traj`` (a run of the
    modal jumping closed loop)."""
    to = traj.event_times("liftoff")
    td = traj.event_times("touchdown")
    if len(to) == 0 or not np.any(td < to[-1]):
        raise ModelError("stance_symmetry needs a run with a complete stance")
    t_to, t_td = to[-1], td[td < to[-1]][-1]
    po = traj.event_times("pushoff")
    po = po[(po > t_td) & (po < t_to)]
    names = traj.system.state_names

    def sample(t, which):
        return np.flatnonzero(np.abs(traj.t - t) <= 1e-12 * max(1.0, t))[which]

    hip, foot = traj.output("hip_x"), traj.output("foot_x")
    i_td, i_pre, i_to = sample(t_td, -1), sample(t_td, 0), sample(t_to, 0)
    off_td, off_to = float(hip[i_td] - foot[i_td]), float(hip[i_to] - foot[i_to])

    def velocity(i):
        x = traj.x[i]
        return float(x[names.index("x_b1d")]), float(x[names.index("x_b2d")])

    return StanceSymmetry(
        offset_td=off_td,
        offset_to=off_to,
        asymmetry=abs(off_td + off_to) / max(abs(off_td) + abs(off_to), 1e-300),
        velocity_td=velocity(i_pre),
        velocity_to=velocity(i_to),
        duration=float(t_to - t_td),
        pushoff_fraction=float((po[0] - t_td) / (t_to - t_td)) if len(po) else float("nan"),
    )


@dataclass(frozen=True)
class Structure:
    """Features of a takeoff fixed point that do not depend on the unprinted parameters.

    ``rate_ratio``: ``qd_hip / qd_knee`` (``-1/2`` for a leg extending exactly along its
    axis between equal segments); ``leg_axis``: hip-to-foot angle ``q_hip + q_knee/2``
    from the downward vertical, backward +; ``takeoff_angle``: ``atan2(xd_b, zd_b)``;
    ``signs_agree``: ``z_b < 0`` (leg still bent), ``xd_b, zd_b > 0`` (forward and up),
    knee extending (``qd_knee`` against ``q_knee``), hip rate against the knee rate.
    """

    rate_ratio: float
    leg_axis: float
    takeoff_angle: float
    signs_agree: bool


def structure(chi) -> Structure:
    """:class:`Structure` of a fixed point in the paper's coordinates."""
    _, z, hip, knee, xd, zd, hipd, kneed = np.asarray(chi, dtype=float).ravel()
    signs = z < 0 and xd > 0 and zd > 0 and kneed * knee < 0 and hipd * kneed < 0
    return Structure(
        rate_ratio=float(hipd / kneed),
        leg_axis=float(hip + knee / 2),
        takeoff_angle=float(np.arctan2(xd, zd)),
        signs_agree=bool(signs),
    )


def relative_shift(chi_a, chi_b) -> float:
    """Size of the fixed-point shift from ``chi_a`` to ``chi_b`` (Fig. 8 to Fig. 9): the
    largest of ``|delta| / |chi_a|`` over the pairs (joint angles), (hip velocity), (joint
    rates), so that an entry near zero does not blow the ratio up (``x_b = 0`` and the
    2-digit ``z_b`` excluded)."""
    a, b = (np.asarray(c, dtype=float).ravel() for c in (chi_a, chi_b))
    groups = (slice(2, 4), slice(4, 6), slice(6, 8))
    return float(max(np.linalg.norm(b[g] - a[g]) / np.linalg.norm(a[g]) for g in groups))
