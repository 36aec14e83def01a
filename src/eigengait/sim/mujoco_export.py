"""Export a planar multibody model to MuJoCo (MJCF): the full-order physics engine step.

:func:`export_mujoco` rebuilds the kinematic tree of a model's
:class:`~eigengait.model.multibody.PlanarMultibody` (kept in its
:class:`~eigengait.model.mechanics.Mechanics`) as an MJCF document and compiles it with
``mujoco``:

* every frame made by a joint becomes a MuJoCo body: a floating base gets ``slide x``,
  ``slide z`` and ``hinge`` (axis ``-y``, so that positive angles turn ``x`` towards ``z``
  as in :func:`eigengait.model.multibody.rot`) for the coordinates it has; a revolute frame
  a hinge; a prismatic frame a slide along its axis. Rigid offsets (``translate``) are
  folded into the body they hang from;
* masses, centres of mass and central inertias are evaluated at the model's parameters
  and lumped per MuJoCo body (parallel-axis theorem); a planar model needs only
  ``I_yy`` (the other two principal moments are set equal to it, floor 1e-12 kg m^2);
* the map between our coordinates and MuJoCo's is affine, ``qpos = A q + c`` and
  ``qvel = A qd`` (absolute link angles become relative hinges; linear couplings with as
  many joints as coordinates are allowed); :class:`MujocoModel` carries ``A``, ``c`` and
  the state indices and converts in both directions;
* springs and dampers: the generalized force of the chosen ``mode`` beyond inertia,
  Coriolis and gravity, ``Q(q, qd) = M qdd_mode + C qd + dU_g/dq`` (springs, damping,
  held inputs), mapped to MuJoCo's coordinates as ``A^-T Q``. When it is a diagonal linear
  spring-damper in ``qpos`` it becomes joint ``stiffness``/``springref``/``damping``;
  otherwise it is applied exactly, through MuJoCo's passive-force callback
  (``mjcb_passive``, evaluated in every stage of the integrator), by
  :func:`eigengait.sim.mujoco_run.step`. The mode should be one without ground contact
  (``flight``): MuJoCo's contact replaces ours;
* feet: spheres of :attr:`GroundContact.radius` at the named points, on a plane lowered
  by the radius, so that contact starts when the point reaches ``z = 0`` as in our
  point-contact models. The ground's stiffness ``k`` [N/m] and damping ``d`` [N s/m] map
  to MuJoCo's direct ``solref = (-k Ahat, -d Ahat)`` with a constant impedance
  ``solimp = (d0, d0, ...)``, ``d0`` small: MuJoCo's normal force is then
  ``f = -(A + R)^-1 (a_u - a_ref)`` with ``R = (1 - d0)/d0 Ahat`` (``Ahat`` MuJoCo's
  diagonal approximation of the contact's inverse inertia, from ``body_invweight0``),
  which tends to ``-(k r + d v)`` for ``d0 -> 0`` (relative error about ``d0``; MuJoCo
  modelling guide, "Solver parameters", direct format). Friction: elliptic cone with
  ``mu``; MuJoCo's friction is soft (a viscous creep, set by ``impratio``).

Shapes: ``A`` (nq, nq); states are our full state vectors (``nx``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import casadi as ca
import numpy as np

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.model.multibody import Frame, PlanarMultibody

_INERTIA_FLOOR = 1e-12


@dataclass(frozen=True)
class GroundContact:
    """A compliant ground for the exported feet: normal stiffness [N/m] and damping
    [N s/m] (our :func:`~eigengait.model.contact.compliant_ground_force`), Coulomb
    friction ``mu``, foot sphere ``radius`` [m], MuJoCo impedance ``d0`` (``solimp``) and
    friction ``impratio``."""

    stiffness: float = 1e6
    damping: float = 10.0
    mu: float = 1.0
    radius: float = 0.005
    d0: float = 1e-4
    impratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("stiffness", "radius", "mu"):
            if not getattr(self, name) > 0:
                raise ModelError(
                    f"GroundContact.{name} must be positive, got {getattr(self, name)}"
                )
        if self.damping < 0:
            raise ModelError(f"GroundContact.damping must be >= 0, got {self.damping}")
        if not 1e-4 <= self.d0 <= 0.9999:
            raise ModelError(f"GroundContact.d0 must be in [1e-4, 0.9999] (MuJoCo), got {self.d0}")


@dataclass(frozen=True, eq=False)
class MujocoModel:
    """An exported model: the MJCF text, the compiled ``mujoco.MjModel`` and the maps
    between our states and MuJoCo's ``qpos``/``qvel`` (``qpos = A q + c``, ``qvel = A qd``).

    ``force`` is the generalized force applied through ``mjcb_passive`` (a CasADi
    Function ``(qpos, qvel) -> qfrc``), ``None`` when springs and dampers are native.
    """

    system: HybridSystem
    mode: str
    xml: str
    model: object
    joint_names: tuple[str, ...]
    A: np.ndarray
    c: np.ndarray
    q_index: tuple[int, ...]
    qd_index: tuple[int, ...]
    template: np.ndarray
    params: np.ndarray
    inputs: np.ndarray
    force: ca.Function | None
    feet: tuple[str, ...] = ()
    contact: GroundContact | None = None
    foot_geoms: tuple[int, ...] = field(default=())
    affine: tuple | None = None
    evaluate: object = None  # buffered (compiled) call of ``force``

    def generalized_force(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The callback's force ``A^-T Q`` at ``(qpos, qvel)`` (zero when native); an affine
        force is evaluated as ``f0 + Kq qpos + Kv qvel`` in numpy (no CasADi call)."""
        if self.force is None:
            return np.zeros(len(qpos))
        if self.affine is not None:
            f0, Kq, Kv = self.affine
            return f0 + Kq @ qpos + Kv @ qvel
        if self.evaluate is not None:
            return self.evaluate(qpos, qvel)
        return np.asarray(self.force(qpos, qvel)).ravel()

    def to_mujoco(self, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` of our state ``x`` (``nx``)."""
        x = np.asarray(x, float)
        if x.shape != (self.system.nx,):
            raise ModelError(f"expected a state of shape ({self.system.nx},), got {x.shape}")
        return self.A @ x[list(self.q_index)] + self.c, self.A @ x[list(self.qd_index)]

    def from_mujoco(self, qpos, qvel, x: Sequence[float] | None = None) -> np.ndarray:
        """Our state (``nx``) from MuJoCo's ``qpos``, ``qvel``; entries that are not
        coordinates come from ``x`` (default: the export's template state)."""
        out = np.array(self.template if x is None else x, float)
        out[list(self.q_index)] = np.linalg.solve(self.A, np.asarray(qpos) - self.c)
        out[list(self.qd_index)] = np.linalg.solve(self.A, np.asarray(qvel))
        return out

    def save(self, path) -> None:
        """Write the MJCF document to ``path``."""
        from pathlib import Path

        Path(path).write_text(self.xml)


def _fn(system: HybridSystem, expr) -> ca.Function:
    return ca.Function("ev", [system.x, system.p, system.u], [ca.SX(expr)])


def _joint_frames(mb: PlanarMultibody) -> list[Frame]:
    """The frames made by joints, parents first (every frame reachable from a body or a
    point)."""
    seen: list[Frame] = []
    for f in [b.frame for b in mb.bodies] + [f for f, _ in mb.point_frames.values()]:
        chain = []
        while f is not None and f is not mb.world:
            chain.append(f)
            f = f.parent
        for g in reversed(chain):
            if g.joint in ("base", "revolute", "prismatic") and not any(g is s for s in seen):
                seen.append(g)
    return seen


def _owner(frame: Frame, mb: PlanarMultibody) -> Frame | None:
    """The nearest joint frame at or above ``frame`` (``None``: the world)."""
    while frame is not None and frame is not mb.world:
        if frame.joint in ("base", "revolute", "prismatic"):
            return frame
        frame = frame.parent
    return None


def _joint_values(frame: Frame, mb: PlanarMultibody) -> list[tuple[str, str, ca.SX]]:
    """``(kind, axis, value)`` of each MuJoCo joint of a joint frame (value in our q)."""
    if frame.joint == "base":
        x, z, pitch = mb.base_coordinates[frame]
        out = []
        for coord, kind, axis in ((x, "slide", "1 0 0"), (z, "slide", "0 0 1")):
            if coord is not None:
                out.append((kind, axis, ca.SX(coord)))
        if pitch is not None:
            out.append(("hinge", "0 -1 0", ca.SX(pitch)))
        return out
    parent = frame.parent
    if frame.joint == "revolute":
        return [("hinge", "0 -1 0", frame.theta - parent.theta)]
    ax = np.asarray(frame.axis, float)
    ax = ax / np.linalg.norm(ax)
    local = ca.mtimes(ca.transpose(_rot(parent.theta)), frame.origin - parent.origin)
    return [("slide", f"{ax[0]:.17g} 0 {ax[1]:.17g}", ax[0] * local[0] + ax[1] * local[1])]


def _rot(theta):
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def _local(point_w: np.ndarray, owner_pose) -> np.ndarray:
    o, th = owner_pose
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, s], [-s, c]]) @ (point_w - o)


def export_mujoco(
    system: HybridSystem,
    *,
    mode: str | None = None,
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, float] | None = None,
    state: Mapping[str, float] | None = None,
    feet: Sequence[str] | None = None,
    contact: GroundContact | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    compile: bool = True,
) -> MujocoModel:
    """Export ``system`` (a model whose mechanics carry a ``PlanarMultibody``) to MuJoCo.

    ``mode``: the contact-free mode whose generalized forces (springs, dampers, held
    inputs) are carried over (default ``"flight"`` if present, else the initial mode).
    ``params``/``inputs``: values at which the model is evaluated (defaults: the model's).
    ``state``: the template for states that are not coordinates. ``feet``: point names
    that get contact spheres (default: points whose name contains ``foot``; none
    without ``contact``). ``limits``: ``{joint: (lo, hi)}`` in MuJoCo joint coordinates.
    ``timestep`` [s] and ``integrator`` (``"RK4"``, ``"Euler"``, ``"implicit"``,
    ``"implicitfast"``) go to MJCF ``<option>``. ``compile``: generate C code for a
    nonlinear callback force (:func:`eigengait.sim.codegen.compile_function`, cached on
    disk) and call it through a CasADi buffer (microseconds instead of a millisecond).

    Raises :class:`~eigengait.errors.ModelError` for a model without a multibody tree,
    joint values that are not affine in the coordinates, or more joints than coordinates
    (kinematic loops or couplings MuJoCo would need equality constraints for).
    """
    import mujoco

    mech = system.mechanics
    mb = getattr(mech, "multibody", None)
    if mb is None:
        raise ModelError(
            f"{system.name}: no planar multibody tree in its mechanics; only models built "
            "with PlanarMultibody (and Mechanics(multibody=...)) can be exported to MuJoCo"
        )
    mode = mode or ("flight" if "flight" in system.modes else system.initial_mode)
    if mode not in system.modes:
        raise ModelError(f"{system.name}: unknown mode {mode!r}; modes: {list(system.modes)}")
    p = system.parameter_vector(params)
    u = system.input_vector(inputs)
    names = system.state_names
    q_index = tuple(names.index(s.name()) for s in ca.vertsplit(mech.q))
    qd_index = tuple(names.index(s.name()) for s in ca.vertsplit(mech.qd))
    template = system.state_vector(state)
    nq = len(q_index)

    frames = _joint_frames(mb)
    joints = [(f, *jv) for f in frames for jv in _joint_values(f, mb)]
    if len(joints) != nq:
        raise ModelError(
            f"{system.name}: {len(joints)} joints for {nq} coordinates; MuJoCo export needs "
            "one joint per coordinate (no kinematic couplings or loops)"
        )
    g = ca.vertcat(*(j[3] for j in joints))
    Jg = ca.jacobian(g, mech.q)
    if ca.depends_on(Jg, mech.q):
        raise ModelError(f"{system.name}: a joint value is not affine in the coordinates")
    x0 = template.copy()
    x0[list(q_index)] = 0.0
    A = np.array(_fn(system, Jg)(x0, p, u), float)
    c = np.array(_fn(system, g)(x0, p, u), float).ravel()
    if np.linalg.matrix_rank(A) < nq:
        raise ModelError(f"{system.name}: the joint values do not determine the coordinates")
    x_ref = template.copy()
    x_ref[list(q_index)] = np.linalg.solve(A, -c)

    def at_ref(expr) -> np.ndarray:
        return np.array(_fn(system, expr)(x_ref, p, u), float).ravel()

    pose = {id(f): (at_ref(f.origin), float(at_ref(f.theta)[0])) for f in frames}
    world_pose = (np.zeros(2), 0.0)

    def pose_of(f):
        return world_pose if f is None else pose[id(f)]

    # inertia lumped per MuJoCo body
    lumps: dict[int, list] = {id(f): [] for f in frames}
    for b in mb.bodies:
        owner = _owner(b.frame, mb)
        if owner is None:
            continue  # fixed to the world: no degree of freedom
        com_w = at_ref(b.frame.point(b.com))
        lumps[id(owner)].append(
            (float(at_ref(b.mass)[0]), _local(com_w, pose_of(owner)), float(at_ref(b.inertia)[0]))
        )
    feet = tuple(
        (n for n in mb.point_frames if "foot" in n) if feet is None and contact else feet or ()
    )
    for n in feet:
        if n not in mb.point_frames:
            raise ModelError(
                f"{system.name}: unknown foot point {n!r}; points: {list(mb.point_frames)}"
            )

    joint_names = []
    coordinate_names = {v.name() for v in ca.vertsplit(mech.q)}
    for *_, value in joints:
        sym = [s.name() for s in ca.symvar(value) if s.name() in coordinate_names]
        base = sym[0] if len(sym) == 1 else f"j{len(joint_names)}"
        joint_names.append(base if base not in joint_names else f"{base}_{len(joint_names)}")

    # generalized forces of the mode beyond inertia, Coriolis and gravity (in qpos coords)
    flow = system.modes[mode].flow
    qdd = ca.vertcat(*(flow[i] for i in qd_index))
    Q = ca.mtimes(mech.mass_matrix, qdd) + mb.bias(0)
    qpos_s, qvel_s = ca.SX.sym("qpos", nq), ca.SX.sym("qvel", nq)
    xs = ca.SX(template)
    Ainv = np.linalg.inv(A)
    qs = ca.mtimes(ca.DM(Ainv), qpos_s - ca.DM(c))
    vs = ca.mtimes(ca.DM(Ainv), qvel_s)
    for k, i in enumerate(q_index):
        xs[i] = qs[k]
    for k, i in enumerate(qd_index):
        xs[i] = vs[k]
    Qf = ca.Function("Q", [system.x, system.p, system.u], [Q])
    Qmj = ca.mtimes(ca.DM(Ainv.T), Qf(xs, ca.DM(p), ca.DM(u)))
    force = ca.Function("qfrc", [qpos_s, qvel_s], [Qmj])
    stiffness, springref, damping = _native_spring_damper(force, nq)
    affine, tendons = None, []
    if stiffness is not None:
        force = None
    else:
        affine = affine_force(force, nq)
        tendons = _tendons(affine)
        if tendons:
            force = affine = None

    xml = _mjcf(
        system.name,
        frames,
        joints,
        joint_names,
        pose_of,
        lumps,
        mb,
        feet,
        at_ref,
        float(at_ref(ca.SX(mb.gravity))[0]),
        contact,
        limits or {},
        timestep,
        integrator,
        stiffness,
        springref,
        damping,
        tendons,
    )
    model = mujoco.MjModel.from_xml_string(xml)
    foot_geoms = tuple(
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{n}") for n in feet
    )
    if contact is not None:
        for gid in foot_geoms:
            ahat = float(model.body_invweight0[model.geom_bodyid[gid], 0])
            model.geom_solref[gid] = (-contact.stiffness * ahat, -contact.damping * ahat)
            model.geom_solimp[gid] = (contact.d0, contact.d0, 0.001, 0.5, 2.0)
    return MujocoModel(
        system=system,
        mode=mode,
        xml=xml,
        model=model,
        joint_names=tuple(joint_names),
        A=A,
        c=c,
        q_index=q_index,
        qd_index=qd_index,
        template=template,
        params=p,
        inputs=u,
        force=force,
        feet=feet,
        contact=contact,
        foot_geoms=foot_geoms,
        affine=affine,
        evaluate=_buffered(force, nq, compile) if force is not None and affine is None else None,
    )


def _buffered(fn: ca.Function, nq: int, compile: bool):
    """``(qpos, qvel) -> qfrc`` through a CasADi buffer of ``fn`` (compiled if asked)."""
    if compile:
        from eigengait.sim.codegen import compile_function

        fn = compile_function(fn)
    buf, trigger = fn.buffer()
    a, b, out = np.zeros(nq), np.zeros(nq), np.zeros(nq)
    buf.set_arg(0, memoryview(a))
    buf.set_arg(1, memoryview(b))
    buf.set_res(0, memoryview(out))

    def evaluate(qpos, qvel) -> np.ndarray:
        a[:], b[:] = qpos, qvel
        trigger()
        return out.copy()

    evaluate.keep = (fn, buf)  # the buffer points into fn and these arrays
    return evaluate


def affine_force(force: ca.Function, nq: int, *, samples: int = 4):
    """``(f0, Kq, Kv)`` with ``force(qpos, qvel) = f0 + Kq qpos + Kv qvel`` when the force
    is affine (constant Jacobians at random points), else ``None``."""
    qpos, qvel = ca.SX.sym("a", nq), ca.SX.sym("b", nq)
    F = force(qpos, qvel)
    JK = ca.Function("JK", [qpos, qvel], [ca.jacobian(F, qpos), ca.jacobian(F, qvel)])
    rng = np.random.default_rng(0)
    ref = None
    for _ in range(samples):
        Kq, Kv = (np.array(v, float) for v in JK(rng.normal(size=nq), rng.normal(size=nq)))
        ref = ref or (Kq, Kv)
        if not (np.allclose(Kq, ref[0], 1e-10, 1e-12) and np.allclose(Kv, ref[1], 1e-10, 1e-12)):
            return None
    f0 = np.array(force(np.zeros(nq), np.zeros(nq)), float).ravel()
    return f0, ref[0], ref[1]


def _native_spring_damper(force: ca.Function, nq: int):
    """``(stiffness, springref, damping)`` when ``force`` is ``-K (qpos - ref) - D qvel``
    with constant diagonal ``K``, ``D``, else ``(None,)*3``."""
    aff = affine_force(force, nq)
    if aff is None:
        return None, None, None
    f0, Kq, Kv = aff
    if max(np.abs(M - np.diag(np.diag(M))).max() for M in (Kq, Kv)) > 1e-12:
        return None, None, None
    K, D = -np.diag(Kq), -np.diag(Kv)
    f0 = np.array(force(np.zeros(nq), np.zeros(nq)), float).ravel()  # = K ref
    if np.any((K == 0) & (np.abs(f0) > 1e-12)):
        return None, None, None  # a constant force: not a spring
    springref = np.where(K != 0, f0 / np.where(K != 0, K, 1.0), 0.0)
    return K, springref, D


def _tendons(affine) -> list[tuple[np.ndarray, float, float, float]]:
    """Fixed tendons ``(coef, stiffness, springlength, damping)`` that reproduce an affine
    force ``f0 + Kq qpos + Kv qvel`` with symmetric ``-Kq``, ``-Kv`` >= 0 (eigenvectors of
    the stiffness and damping matrices); ``[]`` when it is not of that form."""
    if affine is None:
        return []
    f0, Kq, Kv = affine
    K, D = -Kq, -Kv
    if not (np.allclose(K, K.T, atol=1e-12) and np.allclose(D, D.T, atol=1e-12)):
        return []
    out = []
    lam, V = np.linalg.eigh(K)
    if lam.min() < -1e-12:
        return []
    rest = V.T @ f0
    for i in range(len(lam)):
        if lam[i] > 1e-12:
            out.append((V[:, i], float(lam[i]), float(rest[i] / lam[i]), 0.0))
        elif abs(rest[i]) > 1e-12:
            return []  # a constant force along a direction without stiffness
    mu, W = np.linalg.eigh(D)
    if mu.min() < -1e-12:
        return []
    out += [(W[:, j], 0.0, 0.0, float(mu[j])) for j in range(len(mu)) if mu[j] > 1e-12]
    return out


def _mjcf(
    name,
    frames,
    joints,
    joint_names,
    pose_of,
    lumps,
    mb,
    feet,
    at_ref,
    gravity,
    contact,
    limits,
    timestep,
    integrator,
    stiffness,
    springref,
    damping,
    tendons=(),
) -> str:
    """The MJCF document (see :func:`export_mujoco`)."""
    children: dict[int | None, list[Frame]] = {}
    owner_of = {id(f): _owner(f.parent, mb) for f in frames}
    for f in frames:
        o = owner_of[id(f)]
        children.setdefault(None if o is None else id(o), []).append(f)
    joint_index = {id(f): [i for i, j in enumerate(joints) if j[0] is f] for f in frames}
    radius = contact.radius if contact else 0.005
    lines: list[str] = []

    def body(f: Frame, depth: int) -> None:
        pad = "  " * depth
        parent = owner_of[id(f)]
        (o, th), (po, pth) = pose_of(f), pose_of(parent)
        rel = _local(o, (po, pth))
        lines.append(
            f'{pad}<body name="b{frames.index(f)}" pos="{rel[0]:.17g} 0 {rel[1]:.17g}" '
            f'axisangle="0 -1 0 {th - pth:.17g}">'
        )
        items = lumps[id(f)]
        m = sum(i[0] for i in items)
        com = sum(i[0] * i[1] for i in items) / m if m > 0 else np.zeros(2)
        inertia = sum(i[2] + i[0] * float(np.sum((i[1] - com) ** 2)) for i in items)
        inertia = max(inertia, _INERTIA_FLOOR)
        lines.append(
            f'{pad}  <inertial pos="{com[0]:.17g} 0 {com[1]:.17g}" mass="{max(m, 1e-9):.17g}" '
            f'diaginertia="{inertia:.17g} {inertia:.17g} {inertia:.17g}"/>'
        )
        for i in joint_index[id(f)]:
            _, kind, axis, _ = joints[i]
            attrs = f'name={quoteattr(joint_names[i])} type="{kind}" axis="{axis}"'
            if stiffness is not None:
                attrs += (
                    f' stiffness="{stiffness[i]:.17g}" springref="{springref[i]:.17g}"'
                    f' damping="{damping[i]:.17g}"'
                )
            if joint_names[i] in limits:
                lo, hi = limits[joint_names[i]]
                attrs += f' limited="true" range="{lo:.17g} {hi:.17g}"'
            lines.append(f"{pad}  <joint {attrs}/>")
        for n in feet:
            pf, local = mb.point_frames[n]
            if _owner(pf, mb) is f:
                pw = at_ref(pf.point(local))
                lp = _local(pw, (o, th))
                lines.append(
                    f'{pad}  <geom name="foot_{n}" type="sphere" size="{radius:.17g}" '
                    f'pos="{lp[0]:.17g} 0 {lp[1]:.17g}" contype="1" conaffinity="0" '
                    f'priority="1" condim="3" mass="0" '
                    f'friction="{contact.mu if contact else 1.0:.17g} 0 0"/>'
                )
        for ch in children.get(id(f), []):
            body(ch, depth + 1)
        lines.append(f"{pad}</body>")

    for f in children.get(None, []):
        body(f, 2)
    impratio = contact.impratio if contact else 1.0
    floor = (
        f'    <geom name="floor" type="plane" size="0 0 1" pos="0 0 {-radius:.17g}" '
        'contype="0" conaffinity="1"/>\n'
        if contact
        else ""
    )
    tendon_xml = ""
    if tendons:
        rows = []
        for i, (coef, k, length, dmp) in enumerate(tendons):
            rows.append(
                f'    <fixed name="spring{i}" stiffness="{k:.17g}" springlength="{length:.17g}" '
                f'damping="{dmp:.17g}">'
            )
            rows += [
                f'      <joint joint={quoteattr(joint_names[j])} coef="{coef[j]:.17g}"/>'
                for j in range(len(coef))
                if abs(coef[j]) > 1e-15
            ]
            rows.append("    </fixed>")
        tendon_xml = "  <tendon>\n" + "\n".join(rows) + "\n  </tendon>\n"
    return (
        f"<mujoco model={quoteattr(name)}>\n"
        '  <compiler angle="radian" inertiafromgeom="false"/>\n'
        f'  <option timestep="{timestep:.17g}" gravity="0 0 {-gravity:.17g}" '
        f'integrator="{integrator}" cone="elliptic" impratio="{impratio:.17g}" '
        'solver="Newton" tolerance="1e-12" iterations="100"/>\n'
        "  <worldbody>\n"
        + floor
        + "\n".join(lines)
        + "\n  </worldbody>\n"
        + tendon_xml
        + "</mujoco>\n"
    )


__all__ = ["GroundContact", "MujocoModel", "export_mujoco"]
