"""Newmark for a second-order system coupled with first-order states (docs/control.md).

The system couples the mechanical DOFs q (n) with first-order states z (m: actuator
lags, filters, an observer) that may read the accelerations q'' (accelerometers):

    M q'' + C q' + K q - Bz z = p_q(t)
    z' - Ga q'' - Gq q - Gv q' - Gz z = p_z(t).

One step of length h applies Newmark (gamma, beta) to q and the generalised
trapezoidal rule with the same gamma to z,

    q* = q_n + h v_n + h^2 (1/2 - beta) a_n,  v* = v_n + h (1 - gamma) a_n,  z* = z_n + h (1 - gamma) z'_n
    q_{n+1} = q* + beta h^2 a_{n+1},         v_{n+1} = v* + gamma h a_{n+1},  z_{n+1} = z* + gamma h z'_{n+1},

with (a_{n+1}, z'_{n+1}) from the two equations at t_{n+1}:

    [ M + gamma h C + beta h^2 K          -gamma h Bz     ] [a]   [p_q + Bz z* - C v* - K q*]
    [ -(Ga + beta h^2 Gq + gamma h Gv)     I - gamma h Gz ] [z'] = [p_z + Gq q* + Gv v* + Gz z*].

For gamma = 1/2, beta = 1/4 this is the trapezoidal rule on x = (q, v, z). The step is
again a time-invariant map x_{n+1} = A x_n + B0 p_n + B1 p_{n+1}, so the modal path of
:mod:`shoefem.dynamics.newmark` runs it unchanged; with m = 0 it is :func:`newmark.build_state_map`.
Nonlinear channels g_j(e_j), e = E x + e_rail(t), entering p through P (roller-pair
linings, saturated actuator commands) go through :func:`newmark.run_newton_steps`.
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Sequence

import numpy as np

from shoefem.dynamics.newmark import NewmarkSettings, StateMap, run_modal, run_newton_steps
from shoefem.validation import check_positive


class CoupledSystem(NamedTuple):
    """Matrices of the coupled system (see the module docstring); n DOFs, m first-order states."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Bz: np.ndarray
    Ga: np.ndarray
    Gq: np.ndarray
    Gv: np.ndarray
    Gz: np.ndarray

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def m(self) -> int:
        return self.Gz.shape[0]


class CoupledResult(NamedTuple):
    """q, v = q', a = q'' (steps, n) and z, z' (steps, m)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    z: np.ndarray
    z_dot: np.ndarray


class NonlinearChannels(NamedTuple):
    """Channels g_j(e_j) with e = E x + e_rail (steps, c) entering p = (p_q, p_z) through P.

    ``forces`` is one ``(g, dg/de) = f(e)`` per channel (floats), or one for all.
    """

    P: np.ndarray
    E: np.ndarray
    e_rail: np.ndarray
    forces: Callable[[float], tuple[float, float]] | Sequence[Callable[[float], tuple[float, float]]]


def build_continuous_matrices(system: CoupledSystem) -> tuple[np.ndarray, np.ndarray]:
    """(Ac, Bc) of x' = Ac x + Bc p for x = (q, v, z) and p = (p_q, p_z)."""
    M, C, K, Bz, Ga, Gq, Gv, Gz = system
    n, m = system.n, system.m
    Minv = np.linalg.inv(M)
    accel = np.hstack([-Minv @ K, -Minv @ C, Minv @ Bz])
    Ac = np.vstack([np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, m))]), accel,
                    Ga @ accel + np.hstack([Gq, Gv, Gz])])
    Bc = np.zeros((2 * n + m, n + m))
    Bc[n:2 * n, :n] = Minv
    Bc[2 * n:, :n] = Ga @ Minv
    Bc[2 * n:, n:] = np.eye(m)
    return Ac, Bc


def build_coupled_state_map(system: CoupledSystem, time_step_s: float,
                            settings: NewmarkSettings = NewmarkSettings()) -> StateMap:
    """The coupled step as x_{n+1} = A x_n + B0 p_n + B1 p_{n+1}, x = (q, v, z), p = (p_q, p_z)."""
    h = check_positive("time_step_s", time_step_s)
    g, b = settings.gamma, settings.beta
    M, C, K, Bz, Ga, Gq, Gv, Gz = system
    n, m = system.n, system.m
    N, P = 2 * n + m, n + m
    Ac, Bc = build_continuous_matrices(system)
    # rows below act on X = [x_n, p_n, p_{n+1}]
    deriv_n = np.hstack([Ac[n:], Bc[n:], np.zeros((n + m, P))])  # (a_n, z'_n)
    a_n, zd_n = deriv_n[:n], deriv_n[n:]
    x_n = np.hstack([np.eye(N), np.zeros((N, 2 * P))])
    q_n, v_n, z_n = x_n[:n], x_n[n:2 * n], x_n[2 * n:]
    q_star = q_n + h * v_n + h * h * (0.5 - b) * a_n
    v_star = v_n + h * (1.0 - g) * a_n
    z_star = z_n + h * (1.0 - g) * zd_n
    p_next = np.hstack([np.zeros((P, N + P)), np.eye(P)])
    lhs = np.block([[M + g * h * C + b * h * h * K, -g * h * Bz],
                    [-(Ga + b * h * h * Gq + g * h * Gv), np.eye(m) - g * h * Gz]])
    rhs = np.vstack([p_next[:n] + Bz @ z_star - C @ v_star - K @ q_star,
                     p_next[n:] + Gq @ q_star + Gv @ v_star + Gz @ z_star])
    unknown = np.linalg.solve(lhs, rhs)
    L = np.vstack([q_star + b * h * h * unknown[:n], v_star + g * h * unknown[:n], z_star + g * h * unknown[n:]])
    return StateMap(A=L[:, :N], B0=L[:, N:N + P], B1=L[:, N + P:])


def _split(system: CoupledSystem, X: np.ndarray, Xdot: np.ndarray, count: int) -> CoupledResult:
    n = system.n
    return CoupledResult(q=X[:, :n], v=X[:, n:2 * n], a=Xdot[:, n:2 * n], z=X[:, 2 * n:2 * n + count],
                         z_dot=Xdot[:, 2 * n:2 * n + count])


def integrate_coupled(system: CoupledSystem, F, time_step_s: float, settings: NewmarkSettings = NewmarkSettings(),
                      *, x0=None, nonlinear: NonlinearChannels | None = None, method: str = "modal",
                      z_outputs: int | None = None, progress: Callable[[int], None] | None = None) -> CoupledResult:
    """Newmark solution of the coupled system driven by the forces ``F`` on the q rows.

    Parameters
    ----------
    system
        The coupled matrices (SI: kg, N s/m, N/m and the state equations' own units).
    F
        Generalised forces p_q at t_i = i h, shape (steps, n), N.
    time_step_s
        h, s.
    x0
        Initial state (q, v, z); zero by default. The initial derivatives follow from
        the equations.
    nonlinear
        Optional implicit channels (Newton per step); the linear paths are used without.
    method
        ``"modal"`` (eigenbasis of the step map, falling back to the loop when it is
        ill-conditioned) or ``"loop"``; ignored with ``nonlinear``.
    z_outputs
        Return z and z' of the first ``z_outputs`` first-order states only (all by
        default); fewer outputs make the modal path cheaper.
    """
    h = check_positive("time_step_s", time_step_s)
    n, m = system.n, system.m
    N = 2 * n + m
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[1] != n or F.shape[0] < 2 or not np.all(np.isfinite(F)):
        raise ValueError(f"force history must be finite with shape (steps >= 2, {n}), got {F.shape}")
    if method not in ("modal", "loop"):
        raise ValueError(f"method must be 'modal' or 'loop', got {method!r}")
    x0 = np.zeros(N) if x0 is None else np.asarray(x0, dtype=float)
    count = m if z_outputs is None else min(int(z_outputs), m)
    step = build_coupled_state_map(system, h, settings)
    Ac, Bc = build_continuous_matrices(system)
    B0, B1 = step.B0[:, :n], step.B1[:, :n]
    if nonlinear is not None:
        U = F[:-1] @ B0.T + F[1:] @ B1.T
        X, G = run_newton_steps(step, nonlinear.P, nonlinear.E, U, nonlinear.e_rail, nonlinear.forces, x0, h,
                                settings, progress=progress)
        Xdot = X @ Ac.T + F @ Bc[:, :n].T + G @ (Bc @ nonlinear.P).T
        return _split(system, X, Xdot, count)
    if method == "modal":
        # outputs (q, v, z[:count]) and their derivatives (v, a, z'[:count]); v is taken once
        rows = np.r_[0:2 * n + count]
        Cy = np.vstack([np.eye(N)[rows], Ac[n:2 * n], Ac[2 * n:2 * n + count]])
        Dy = np.vstack([np.zeros((rows.size, n)), Bc[n:2 * n, :n], Bc[2 * n:2 * n + count, :n]])
        out = run_modal(StateMap(step.A, B0, B1), Cy, Dy, F, x0)
        if out is not None:
            k = rows.size
            return CoupledResult(q=out[:, :n], v=out[:, n:2 * n], a=out[:, k:k + n], z=out[:, 2 * n:k],
                                 z_dot=out[:, k + n:])
    X = np.empty((F.shape[0], N))
    X[0] = x0
    U = F[:-1] @ B0.T + F[1:] @ B1.T
    for i in range(F.shape[0] - 1):
        X[i + 1] = step.A @ X[i] + U[i]
    return _split(system, X, X @ Ac.T + F @ Bc[:, :n].T, count)
