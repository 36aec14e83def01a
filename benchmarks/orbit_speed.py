"""Speed of the orbits layer, measured in one run (issue 5, acceptance 6).

Prints:

* the time of a 100 x 100 SLIP stability map in ``(k, alpha0)`` at the energy of an apex
  at 1 m and 5 m/s (k from 10 to 40 kN/m, alpha0 from 60 to 75 deg): fixed point by
  Gauss-Newton with the energy condition and the non-trivial multiplier at every grid
  point, with eigengait (compiled, batched :func:`eigengait.orbits.stability_map`) and
  with a plain scipy loop (the same Gauss-Newton iteration per point, hand-written numpy
  SLIP strides with ``solve_ivp`` DOP853, central finite-difference Jacobians), and the
  ratio. The scipy loop runs on a random subset of the grid (``--scipy-points``, default
  300; ``0`` runs all 10 000 points) and is extrapolated to the whole grid, with the
  agreement of both on that subset;
* the cost of the exact return-map Jacobian relative to one return and to central finite
  differences (second and fourth order), compiled and on the CasADi virtual machine.

Usage: ``python benchmarks/orbit_speed.py [--n 100] [--scipy-points 300]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eigengait import robots
from eigengait.orbits import (
    NewtonOptions,
    PoincareMap,
    floquet_multipliers,
    stability_map,
)
from eigengait.sim import SimOptions
from sim_speed import best_of, scipy_slip_stride

TOL = 1e-10
NEWTON_TOL = 1e-9
M, L0, G = 80.0, 1.0, 9.81
E0 = M * (0.5 * 5.0**2 + G * 1.0)


def scipy_apex_map(z, k, alpha0):
    """Apex (y, vx) -> next apex with scipy; ``None`` if the stride fails."""
    try:
        _, s = scipy_slip_stride(
            np.array([0.0, z[0], z[1], 0.0]), M, k, L0, alpha0, G, method="DOP853", tol=TOL
        )
    except (IndexError, ValueError):
        return None
    return s[1:3]


def scipy_fixed_point(z0, k, alpha0, max_iter=30, h=1e-6):
    """Gauss-Newton on [P(z) - z, (E(z) - E0)/E0] with central differences."""

    def residual(z):
        zn = scipy_apex_map(z, k, alpha0)
        if zn is None:
            return None
        energy = 0.5 * M * z[1] ** 2 + M * G * z[0]
        return np.array([zn[0] - z[0], zn[1] - z[1], (energy - E0) / E0])

    z = np.array(z0, dtype=float)
    R = residual(z)
    if R is None:
        return None, None
    for _ in range(max_iter):
        if np.abs(R).max() <= NEWTON_TOL:
            break
        J = np.empty((3, 2))
        for i in range(2):
            e = np.zeros(2)
            e[i] = h * max(1.0, abs(z[i]))
            rp, rm = residual(z + e), residual(z - e)
            if rp is None or rm is None:
                return None, None
            J[:, i] = (rp - rm) / (2 * e[i])
        step = np.linalg.lstsq(J, -R, rcond=None)[0]
        lam = 1.0
        while lam >= 1 / 8:
            Rt = residual(z + lam * step)
            if Rt is not None and np.abs(Rt).max() < np.abs(R).max():
                z, R = z + lam * step, Rt
                break
            lam /= 2
        else:
            return None, None
    if np.abs(R).max() > NEWTON_TOL:
        return None, None
    # non-trivial multiplier on the energy level: derivative of y+ along the level curve
    J = np.empty((2, 2))
    for i in range(2):
        e = np.zeros(2)
        e[i] = h * max(1.0, abs(z[i]))
        J[:, i] = (scipy_apex_map(z + e, k, alpha0) - scipy_apex_map(z - e, k, alpha0)) / (2 * e[i])
    grad = np.array([M * G, M * z[1]])
    t = np.array([-grad[1], grad[0]]) / np.hypot(*grad)
    return z, float(t @ J @ t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="grid points per axis")
    parser.add_argument(
        "--scipy-points", type=int, default=300, help="grid points of the scipy loop (0: all)"
    )
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    opts = SimOptions(rtol=TOL, atol=TOL)
    slip = robots.get("slip")
    guess = {"y": 1.0, "vx": 5.0, "vy": 0.0}
    t0 = time.perf_counter()
    pm = PoincareMap(slip, "apex", guess=guess, options=opts, compile=True)
    pm.batch_jacobian(np.tile(pm.reduce(pm.base), (2, 1)))  # compile (or load) outside
    pm.batch(np.tile(pm.reduce(pm.base), (2, 1)))
    t_setup = time.perf_counter() - t0
    ks = np.linspace(10e3, 40e3, args.n)
    alphas = np.radians(np.linspace(60, 75, args.n))
    newton = NewtonOptions(tol=NEWTON_TOL)
    t0 = time.perf_counter()
    smap = stability_map(pm, ("k", ks), ("alpha0", alphas), fix={"energy": E0}, options=newton)
    t_eg = time.perf_counter() - t0

    rng = np.random.default_rng(1)
    n_all = args.n * args.n
    n_sc = n_all if args.scipy_points <= 0 else min(args.scipy_points, n_all)
    pick = rng.choice(n_all, n_sc, replace=False)
    agree_fp, agree_st, found_both, mism = 0, 0, 0, []
    t0 = time.perf_counter()
    results = []
    for flat in pick:
        j, i = divmod(int(flat), args.n)
        results.append(scipy_fixed_point([1.0, 5.0], ks[i], alphas[j]))
    t_sc = (time.perf_counter() - t0) * n_all / n_sc
    for flat, (z, mu) in zip(pick, results, strict=True):
        j, i = divmod(int(flat), args.n)
        eg_found = bool(smap.found[j, i])
        if (z is not None) == eg_found:
            agree_fp += 1
        if z is not None and eg_found:
            found_both += 1
            mism.append(float(np.abs(z - smap.Z[j, i]).max()))
            agree_st += int((abs(mu) < 1) == bool(smap.stable[j, i]))

    # Jacobian cost
    fp_z = smap.Z[
        np.unravel_index(
            np.nanargmin(np.where(smap.found, smap.spectral_radius, np.inf)), smap.found.shape
        )
    ]
    z = fp_z.copy()
    p = pm.params
    t_map = best_of(lambda: pm.evaluate(z, p), args.repeat)
    t_jac = best_of(lambda: pm.jacobian(z, p), args.repeat)
    t_jac_p = best_of(lambda: pm.jacobian(z, p, wrt=slip.parameter_names), args.repeat)
    t_fd2 = 2 * pm.nz * t_map
    t_fd4 = best_of(lambda: pm.jacobian_fd(z, p), max(3, args.repeat // 4))
    pm_vm = PoincareMap(slip, "apex", guess=guess, options=opts)
    t_map_vm = best_of(lambda: pm_vm.evaluate(z, p), args.repeat)
    t_jac_vm = best_of(lambda: pm_vm.jacobian(z, p), args.repeat)
    exact, fd = pm.jacobian(z, p).A, pm.jacobian_fd(z, p).A
    fl = floquet_multipliers(pm, z, p, jacobian=exact)

    s = smap.summary()
    print(
        f"SLIP stability map {args.n} x {args.n} in (k, alpha0) at E = {E0:.1f} J "
        f"(apex 1 m, 5 m/s); rtol = atol = {TOL:g}, Newton tol {NEWTON_TOL:g}"
    )
    print(f"  fixed points found {s['found']}, stable {s['stable']}; work {s['stats']}")
    print(
        f"  eigengait, compiled + batched: {t_eg:8.2f} s  (one-off compile/load "
        f"{t_setup:.2f} s, not included)"
    )
    label = "all points" if n_sc == n_all else f"{n_sc} random points, extrapolated"
    print(f"  scipy loop (DOP853, FD Newton): {t_sc:8.2f} s  ({label})")
    print(f"  ratio scipy / eigengait: {t_sc / t_eg:.1f}x (target >= 20x)")
    print(
        f"  agreement on the {n_sc} points: fixed point found/not found "
        f"{agree_fp}/{n_sc}; stability verdict {agree_st}/{found_both}; largest fixed-point "
        f"difference {max(mism, default=math.nan):.2e}"
    )
    print(f"\nReturn-map Jacobian (2 x 2 reduced, at a stable fixed point; best of {args.repeat})")
    print(f"  one return, compiled          {t_map * 1e3:8.4f} ms")
    print(
        f"  exact Jacobian, compiled      {t_jac * 1e3:8.4f} ms = {t_jac / t_map:5.2f} x "
        f"one return = {t_jac / t_fd2:5.2f} x central FD (2nd order, {2 * pm.nz} returns) "
        f"= {t_jac / t_fd4:5.3f} x 4th-order FD"
    )
    print(
        f"  exact Jacobian incl. all {slip.np} parameters, compiled {t_jac_p * 1e3:8.4f} ms "
        f"= {t_jac_p / t_map:5.2f} x one return"
    )
    print(
        f"  CasADi VM: one return {t_map_vm * 1e3:.4f} ms, exact Jacobian "
        f"{t_jac_vm * 1e3:.4f} ms = {t_jac_vm / t_map_vm:.2f} x one return"
    )
    print(
        f"  exact vs 4th-order FD Jacobian: max difference {np.abs(exact - fd).max():.2e}; "
        f"non-trivial multiplier {fl.nontrivial[0].real:.6f}"
    )


if __name__ == "__main__":
    main()
