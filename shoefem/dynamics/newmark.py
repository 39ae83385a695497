"""Newmark time integration of ``M q'' + C q' + K q = f(t)`` (+ nonlinear shoe forces).

One step of length h in the acceleration form, with (gamma, beta) free
(average acceleration gamma = 1/2, beta = 1/4 by default):

    q* = q_n + h v_n + h^2 (1/2 - beta) a_n,      v* = v_n + h (1 - gamma) a_n
    (M + gamma h C + beta h^2 K) a_{n+1} = f_{n+1} - C v* - K q*
    q_{n+1} = q* + beta h^2 a_{n+1},              v_{n+1} = v* + gamma h a_{n+1}.

The matrix S = M + gamma h C + beta h^2 K is factorised once. Because a_n follows
from the equation of motion at t_n, a_n = M^-1 (f_n - C v_n - K q_n), the linear
step is the time-invariant map of the state x = (q, v)

    x_{n+1} = A x_n + B0 f_n + B1 f_{n+1}.

:func:`integrate_linear` runs this map in the eigenbasis of A, where it splits into
scalar recursions z_{n+1} = lambda z_n + u_n evaluated by ``scipy.signal.lfilter``
(one complex mode per conjugate pair); ``method="loop"`` is the plain step-by-step
reference. The result is the Newmark solution itself, not an approximation of it.

Nonlinear shoe forces g_j(delta_j), delta_j = yr_j - yd_j (the roller pairs of
:mod:`shoefem.curve.lining_curve`), enter f on the shoe rows. The step is implicit in g_{n+1}:
with the state prediction x* = A x_n + B0 (f_n + P g_n) + B1 f_{n+1} the shoe
deflections solve the 4 equations

    R(delta) = delta - (yr_{n+1} - P^T q*) + S_g g(delta) = 0,   S_g = P^T (B1 P)_q,

by Newton's method with the Jacobian dR/ddelta = I + S_g diag(g'(delta)), after which
x_{n+1} = x* + B1 P g(delta). The shoes couple only through the frame, so S_g is
diagonal to ~1e-5 at h = 1 ms: each step first iterates with the Jacobian's diagonal
(the residual R is the exact one, so the root is the same) and falls back to the full
Jacobian if that has not converged after ``diagonal_newton_iterations``. Iterations
stop when the update is below ``newton_tolerance_m``; a step that does not converge
raises an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from operator import mul
from typing import Callable, ClassVar, NamedTuple

import numpy as np
import scipy.linalg

from shoefem.threads import one_blas_thread as _one_blas_thread
from shoefem.validation import check_min_int, check_nonnegative, check_positive

_CHUNK = 1 << 12


@dataclass(frozen=True, kw_only=True)
class NewmarkSettings:
    """Numerical controls of the Newmark integrator.

    Parameters
    ----------
    gamma, beta
        Newmark parameters (dimensionless); gamma >= 0, beta >= 0.
    newton_tolerance_m
        Convergence threshold on the Newton update of a shoe deflection, m.
    max_newton_iterations
        Newton iterations with the full Jacobian allowed per step before giving up.
    diagonal_newton_iterations
        Iterations with the Jacobian's diagonal tried first in each step (0: full
        Jacobian from the start).
    """

    SECTION: ClassVar[str] = "newmark"

    gamma: float = 0.5
    beta: float = 0.25
    newton_tolerance_m: float = 1e-13
    max_newton_iterations: int = 25
    diagonal_newton_iterations: int = 8

    def __post_init__(self):
        check_nonnegative("gamma", self.gamma)
        check_nonnegative("beta", self.beta)
        check_positive("newton_tolerance_m", self.newton_tolerance_m)
        check_min_int("max_newton_iterations", self.max_newton_iterations, 1)
        check_min_int("diagonal_newton_iterations", self.diagonal_newton_iterations, 0)


class NewmarkResult(NamedTuple):
    """Displacements q (m or rad), velocities v and accelerations a, each (steps, ndof)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


class StateMap(NamedTuple):
    """The linear Newmark step x_{n+1} = A x_n + B0 f_n + B1 f_{n+1}, x = (q, v)."""

    A: np.ndarray
    B0: np.ndarray
    B1: np.ndarray


def build_state_map(M, C, K, time_step_s: float, settings: NewmarkSettings = NewmarkSettings()) -> StateMap:
    """The Newmark step as a linear map of (q_n, v_n, f_n, f_{n+1})."""
    h = check_positive("time_step_s", time_step_s)
    g, b = settings.gamma, settings.beta
    n = M.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    Minv = np.linalg.inv(M)
    # rows below act on X = [q_n, v_n, f_n, f_{n+1}]
    a_n = np.hstack([-Minv @ K, -Minv @ C, Minv, zero])
    q_star = np.hstack([eye, h * eye, zero, zero]) + h * h * (0.5 - b) * a_n
    v_star = np.hstack([zero, eye, zero, zero]) + h * (1.0 - g) * a_n
    S = M + g * h * C + b * h * h * K
    a_next = np.linalg.solve(S, np.hstack([zero, zero, zero, eye]) - C @ v_star - K @ q_star)
    L = np.vstack([q_star + b * h * h * a_next, v_star + g * h * a_next])
    return StateMap(A=L[:, :2 * n], B0=L[:, 2 * n:3 * n], B1=L[:, 3 * n:])


def _accelerations(M, C, K, F, q, v):
    return np.linalg.solve(M, (F - v @ C.T - q @ K.T).T).T


def _check_inputs(M, F, q0, v0):
    n = M.shape[0]
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[1] != n or F.shape[0] < 2:
        raise ValueError(f"force history must have shape (steps >= 2, {n}), got {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ValueError("force history contains NaN or infinity")
    q0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
    v0 = np.zeros(n) if v0 is None else np.asarray(v0, dtype=float)
    return F, q0, v0


def _loop(M, C, K, F, h, settings, q0, v0):
    g, b = settings.gamma, settings.beta
    factor = scipy.linalg.lu_factor(M + g * h * C + b * h * h * K)
    steps, n = F.shape
    q, v, a = np.empty((steps, n)), np.empty((steps, n)), np.empty((steps, n))
    q[0], v[0] = q0, v0
    a[0] = np.linalg.solve(M, F[0] - C @ v0 - K @ q0)
    for i in range(steps - 1):
        q_star = q[i] + h * v[i] + h * h * (0.5 - b) * a[i]
        v_star = v[i] + h * (1.0 - g) * a[i]
        a[i + 1] = scipy.linalg.lu_solve(factor, F[i + 1] - C @ v_star - K @ q_star)
        q[i + 1] = q_star + b * h * h * a[i + 1]
        v[i + 1] = v_star + g * h * a[i + 1]
    return NewmarkResult(q, v, a)


def run_modal(step: StateMap, Cy, Dy, F, x0):
    """Outputs ``y_i = Cy x_i + Dy f_i`` of the linear step map run in its eigenbasis.

    ``step`` acts on the state x (N) and the input f (columns of B0, B1); ``Cy``
    (ny x N) and ``Dy`` (ny x nf) give the outputs. Returns (steps, ny), or None when
    the eigenvectors of A (after balancing) are too ill-conditioned for the modal path.
    """
    import scipy.signal   # here, not at import: it costs 0.5 s of every shoefem command's start
    A, B0, B1 = step
    # states of mixed units (m, m/s, N): balance A by an exact power-of-2 scaling D first, so the
    # conditioning test judges the modes and not the units; A = D V Lambda V^-1 D^-1
    balanced, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    lam, V = np.linalg.eig(balanced)
    if np.linalg.cond(V) > 1e8:
        return None
    W, Winv = scale[:, None] * V, np.linalg.inv(V) / scale[None, :]
    # one complex recursion per conjugate pair (weight 2) and a real one per real mode
    pairs, real = np.flatnonzero(lam.imag > 0.0), np.flatnonzero(lam.imag == 0.0)
    lam_c, lam_r, nc = lam[pairs], lam[real].real, pairs.size
    Winv0, Winv1 = Winv @ B0, Winv @ B1

    def inputs(G):
        # columns (re_0, im_0, re_1, im_1, ..., real modes): one real product, then a complex view
        return np.hstack([np.ascontiguousarray(G[pairs].T).view(np.float64), G[real].real.T])

    G0, G1 = inputs(Winv0), inputs(Winv1)
    Wc, Wr = (Cy @ (2.0 * W[:, pairs])).T, (Cy @ W[:, real].real).T
    # Re(z w) = Re z Re w - Im z Im w: one real product on the interleaved modal states
    Wri = np.empty((2 * nc + real.size, Cy.shape[0]))
    Wri[0:2 * nc:2], Wri[1:2 * nc:2], Wri[2 * nc:] = Wc.real, -Wc.imag, Wr
    Dout = np.asarray(Dy).T
    z0 = Winv @ x0
    zc, zr = z0[pairs], z0[real].real
    steps = F.shape[0]
    out = np.empty((steps, Cy.shape[0]))
    # chunks small enough for the temporaries to stay in cache
    with _one_blas_thread():
        for start in range(0, steps, _CHUNK):
            stop = min(start + _CHUNK, steps)
            # drive[0] = z_start, drive[i] = u_{start+i-1}, so lfilter returns z_start .. z_stop-1
            drive = np.empty((stop - start, 2 * nc + real.size))
            drive[1:] = F[start:stop - 1] @ G0 + F[start + 1:stop] @ G1
            complex_part = drive[:, :2 * nc].view(complex)
            complex_part[0], drive[0, 2 * nc:] = zc, zr
            for k in range(nc):
                complex_part[:, k] = scipy.signal.lfilter([1.0], [1.0, -lam_c[k]], complex_part[:, k])
            for k in range(real.size):
                drive[:, 2 * nc + k] = scipy.signal.lfilter([1.0], [1.0, -lam_r[k]], drive[:, 2 * nc + k])
            out[start:stop] = drive @ Wri + F[start:stop] @ Dout
            if stop < steps:
                u = F[stop - 1] @ G0 + F[stop] @ G1
                zc = lam_c * complex_part[-1] + u[:2 * nc].view(complex)
                zr = lam_r * drive[-1, 2 * nc:] + u[2 * nc:]
    return out


def _modal(M, C, K, F, h, settings, q0, v0):
    n = M.shape[0]
    # outputs (q, v, a) = C_y x + D_y f, with a = M^-1 (f - C v - K q)
    Minv = np.linalg.inv(M)
    Cy = np.vstack([np.eye(2 * n), np.hstack([-Minv @ K, -Minv @ C])])
    Dy = np.vstack([np.zeros((2 * n, n)), Minv])
    out = run_modal(build_state_map(M, C, K, h, settings), Cy, Dy, F, np.concatenate([q0, v0]))
    if out is None:
        return None
    return NewmarkResult(out[:, :n], out[:, n:2 * n], out[:, 2 * n:])


def integrate_linear(M, C, K, F, time_step_s: float, settings: NewmarkSettings = NewmarkSettings(), *,
                     q0=None, v0=None, method: str = "modal") -> NewmarkResult:
    """Newmark solution of ``M q'' + C q' + K q = f`` on a uniform time grid.

    Parameters
    ----------
    M, C, K
        Mass (kg), damping (N s/m) and stiffness (N/m) matrices, n x n.
    F
        Generalised forces at t_i = i h, shape (steps, n), N.
    time_step_s
        h, s.
    q0, v0
        Initial displacement (m) and velocity (m/s); zero by default. The initial
        acceleration follows from the equation of motion.
    method
        ``"modal"`` (fast, eigenbasis of the step map; falls back to the loop when the
        eigenvectors are ill-conditioned) or ``"loop"`` (step by step).
    """
    h = check_positive("time_step_s", time_step_s)
    F, q0, v0 = _check_inputs(M, F, q0, v0)
    if method not in ("modal", "loop"):
        raise ValueError(f"method must be 'modal' or 'loop', got {method!r}")
    if method == "modal":
        result = _modal(M, C, K, F, h, settings, q0, v0)
        if result is not None:
            return result
    return _loop(M, C, K, F, h, settings, q0, v0)


ShoeForce = Callable[[float], tuple[float, float]]


def _evaluators(shoe_force, count):
    """One ``(g, dg) = f(e)`` per channel from a single callable or a sequence of them."""
    return [shoe_force] * count if callable(shoe_force) else list(shoe_force)


def _full_newton(delta, target, S, shoe_force, tol, max_iter):
    """Newton with the full Jacobian I + S diag(g'); returns (delta, g, g') or None."""
    delta = np.array(delta)
    forces = _evaluators(shoe_force, delta.size)
    for _ in range(max_iter):
        g, dg = map(np.array, zip(*[force(d) for force, d in zip(forces, delta)]))
        step = np.linalg.solve(np.eye(delta.size) + S * dg, target - delta - S @ g)
        delta = delta + step
        if np.max(np.abs(step)) <= tol:
            g, dg = map(np.array, zip(*[force(d) for force, d in zip(forces, delta)]))
            return delta.tolist(), g.tolist(), dg.tolist()
    return None


def _diagonal_newton(S, shoe_force, tol, iterations):
    """``solve(target, g) -> g_new or None``: Newton with the Jacobian's diagonal, on floats.

    Solves delta + S g(delta) = target from the predictor delta = target - S g_old;
    returns the forces g at the root, or None if ``iterations`` did not converge.
    ``shoe_force`` is one evaluator for every channel or a sequence of them.
    """
    rows, S_rows, S_diag = range(len(S)), S.tolist(), np.diag(S).tolist()
    forces = _evaluators(shoe_force, len(S))

    def solve(target, g):
        delta = [target[j] - sum(map(mul, S_rows[j], g)) for j in rows]
        for _ in range(iterations):
            pairs = [force(d) for force, d in zip(forces, delta)]
            g = [pair[0] for pair in pairs]
            steps = [(target[j] - delta[j] - sum(map(mul, S_rows[j], g))) / (1.0 + S_diag[j] * pairs[j][1])
                     for j in rows]
            delta = [d + step for d, step in zip(delta, steps)]
            if max(map(abs, steps)) <= tol:
                return [gj + pair[1] * step for gj, pair, step in zip(g, pairs, steps)]
        return None

    if len(S) != 4 or not callable(shoe_force):
        return solve
    (s00, s01, s02, s03), (s10, s11, s12, s13), (s20, s21, s22, s23), (s30, s31, s32, s33) = S_rows

    def solve_four(target, g):
        # the same iteration unrolled for the four shoes (twice as fast in CPython)
        t0, t1, t2, t3 = target
        g0, g1, g2, g3 = g
        d0 = t0 - (s00 * g0 + s01 * g1 + s02 * g2 + s03 * g3)
        d1 = t1 - (s10 * g0 + s11 * g1 + s12 * g2 + s13 * g3)
        d2 = t2 - (s20 * g0 + s21 * g1 + s22 * g2 + s23 * g3)
        d3 = t3 - (s30 * g0 + s31 * g1 + s32 * g2 + s33 * g3)
        for _ in range(iterations):
            (g0, k0), (g1, k1), (g2, k2), (g3, k3) = shoe_force(d0), shoe_force(d1), shoe_force(d2), shoe_force(d3)
            e0 = (t0 - d0 - (s00 * g0 + s01 * g1 + s02 * g2 + s03 * g3)) / (1.0 + s00 * k0)
            e1 = (t1 - d1 - (s10 * g0 + s11 * g1 + s12 * g2 + s13 * g3)) / (1.0 + s11 * k1)
            e2 = (t2 - d2 - (s20 * g0 + s21 * g1 + s22 * g2 + s23 * g3)) / (1.0 + s22 * k2)
            e3 = (t3 - d3 - (s30 * g0 + s31 * g1 + s32 * g2 + s33 * g3)) / (1.0 + s33 * k3)
            d0, d1, d2, d3 = d0 + e0, d1 + e1, d2 + e2, d3 + e3
            if max(abs(e0), abs(e1), abs(e2), abs(e3)) <= tol:
                return [g0 + k0 * e0, g1 + k1 * e1, g2 + k2 * e2, g3 + k3 * e3]
        return None

    return solve_four


def run_newton_steps(step: StateMap, P, E, U, e_rail, shoe_force, x0, time_step_s: float,
                     settings: NewmarkSettings, *,
                     progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run ``x_{n+1} = A x_n + B0 (u_n + P g_n) + B1 (u_{n+1} + P g_{n+1})`` with g implicit.

    The m channels have inputs e = E x + e_rail(t) and outputs g_j = g_j(e_j); ``U``
    (steps - 1, N) holds B0 u_n + B1 u_{n+1}. Each step solves
    e + S g(e) = E x* + e_rail_{n+1}, S = -E B1 P, by the diagonal-then-full Newton of
    this module. Returns the states (steps, N) and channel outputs (steps, m).
    """
    A, B0, B1 = step
    N, m = A.shape[0], P.shape[1]
    steps = U.shape[0] + 1
    # w = [x_n, g_n, g_{n+1}] and x_{n+1} = AB w + U_n
    AB = np.hstack([A, B0 @ P, B1 @ P])
    S = -E @ B1 @ P
    A_e = E @ AB[:, :N + m]
    T = e_rail[1:] + U @ E.T
    tol, max_iter = settings.newton_tolerance_m, settings.max_newton_iterations
    diagonal = _diagonal_newton(S, shoe_force, tol, settings.diagonal_newton_iterations)
    forces = _evaluators(shoe_force, m)

    # history rows [x_n, g_n]; the working vector w = [x_n, g_n, g_{n+1}] is updated in place
    history = np.empty((steps, N + m))
    w = np.zeros(N + 2 * m)
    w_state, w_x, w_g, w_next = w[:N + m], w[:N], w[N:N + m], w[N + m:]
    w_x[:] = x0
    g = [force(e)[0] for force, e in zip(forces, (E @ x0 + e_rail[0]).tolist())]
    w_g[:] = g
    history[0] = w_state
    e_buffer, x_buffer = np.empty(m), np.empty(N)
    for i in range(steps - 1):
        np.matmul(A_e, w_state, out=e_buffer)
        target = np.add(T[i], e_buffer, out=e_buffer).tolist()
        solved = diagonal(target, g)
        if solved is None:
            # restart from the predictor with the full Jacobian
            start = (np.array(target) - S @ np.array(g)).tolist()
            solved = _full_newton(start, np.array(target), S, shoe_force, tol, max_iter)
            if solved is None:
                raise RuntimeError(f"Newton did not converge in step {i + 1} (t = {(i + 1) * time_step_s:.6g} s) "
                                   f"after {max_iter} iterations")
            solved = solved[1]
        g = solved
        w_next[:] = g
        np.matmul(AB, w, out=x_buffer)
        np.add(x_buffer, U[i], out=w_x)
        w_g[:] = g
        history[i + 1] = w_state
        if progress is not None and (i + 1) % 10000 == 0:
            progress(i + 1)
    return history[:, :N], history[:, N:]


def integrate_nonlinear(M, C, K, F, yr, shoe_force: ShoeForce, shoe_dofs, time_step_s: float,
                        settings: NewmarkSettings = NewmarkSettings(), *, q0=None, v0=None,
                        progress: Callable[[int], None] | None = None) -> NewmarkResult:
    """Newmark with shoe forces g(delta_j), delta_j = yr_j - q[shoe_dofs[j]], Newton per step.

    Parameters
    ----------
    M, C, K, F
        As for :func:`integrate_linear`; K and F without the nonlinear springs.
    yr
        Rail displacements at the shoes, (steps, m), m.
    shoe_force
        ``g, dg = shoe_force(delta)`` for one float delta (m): the force on a shoe (N)
        along +q and its derivative dg/ddelta (N/m), e.g.
        :meth:`shoefem.curve.lining_curve.RollerPair.scalar_evaluator`.
    shoe_dofs
        The m DOF indices the forces act on.
    progress
        Called with the number of steps done every 10,000 steps.

    Notes
    -----
    Each step first iterates with the diagonal of the Jacobian (the shoes couple only
    through the frame, so its off-diagonal terms are ~1e-5 of the diagonal ones at
    h = 1 ms): the residual is the exact one, so the converged root is the same. A step
    where that stalls is redone with the full Jacobian.
    """
    h = check_positive("time_step_s", time_step_s)
    F, q0, v0 = _check_inputs(M, F, q0, v0)
    yr = np.asarray(yr, dtype=float)
    dofs = np.asarray(shoe_dofs)
    steps, n, m = F.shape[0], M.shape[0], dofs.size
    if yr.shape != (steps, m):
        raise ValueError(f"yr must have shape {(steps, m)}, got {yr.shape}")
    step = build_state_map(M, C, K, h, settings)
    P = np.zeros((n, m))
    P[dofs, range(m)] = 1.0
    E = np.hstack([-P.T, np.zeros((m, n))])
    U = F[:-1] @ step.B0.T + F[1:] @ step.B1.T
    X, G = run_newton_steps(step, P, E, U, yr, shoe_force, np.concatenate([q0, v0]), h, settings,
                            progress=progress)
    q, v = X[:, :n], X[:, n:]
    return NewmarkResult(q, v, _accelerations(M, C, K, F + G @ P.T, q, v))
