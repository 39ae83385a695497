"""Load stepping and Newton-Raphson for a :class:`~shoefem.system.MechanicalSystem`.

The load factor lam runs from 0 to 1; Dirichlet values and external forces scale with it.
At each increment lam_n -> lam_n+1 the equilibrium R(u) = 0 on the free DOFs is solved
by Newton's method with the consistent tangent K = dR/du (:mod:`shoefem.kernels`)::

    K(u_k) du = -R(u_k) (free DOFs; prescribed DOFs held at lam_n+1 * value),
    u_k+1 = u_k + alpha du

Predictor: the converged path extrapolated to lam_n+1 by the Lagrange polynomial through
the last two or three converged states (linear: u_n + (dlam / dlam_prev)(u_n - u_n-1)),
with the prescribed values of lam_n+1; at the first increment (or when extrapolation
inverts elements) the tangent at u_n spreads the prescribed increment du_c over the free
DOFs, K_ff du_f = -R_f(u_n) - K_fc du_c. Line search on the slope s(alpha) = du.R(u + alpha du):
alpha = 1 unless det F <= 0 or |s(1)| > 0.8 |s(0)| with no decrease of ||R||. Converged when
||R_free|| <= residual_rtol * max(||R_fixed||, ||f_ext||) (reactions and loads, N).
An increment that diverges (iteration limit, inverted elements, linear-solver failure)
is halved and retried (cutback); after ``easy_iterations`` or fewer iterations the next
increment grows by ``growth_factor``, never beyond the nominal increment 1/steps, and the
stepping always lands on the nominal load levels k/steps. Below ``min_step`` it stops with
:class:`SolveError` naming the last converged load factor; the converged steps are
attached to the error, and nothing is written.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from shoefem.kernels import InvertedElementError
from shoefem.linsolve import LINEAR_SOLVERS, LinearSolveError, make_linear_solver, serial_openblas
from shoefem.linsolve import constrain as _constrain
from shoefem.system import MechanicalSystem, ResidualTerm  # noqa: F401  (ResidualTerm re-exported)
from shoefem.validation import check_min_int, check_range

LOG = logging.getLogger(__name__)

__all__ = ["SolverSettings", "StepResult", "SolveResult", "SolveError", "solve_system", "ResidualTerm"]


class SolveError(RuntimeError):
    """The load stepping failed; ``result`` holds the steps converged before."""

    def __init__(self, message: str, result: SolveResult):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True, kw_only=True)
class SolverSettings:
    """Numerical controls of the load stepping and the Newton iterations.

    ========================  =======  ===================================================
    name                      default  meaning
    ========================  =======  ===================================================
    steps                     10       nominal equal increments of the load factor
    max_iterations            25       Newton iterations before an increment is cut back
    residual_rtol             1e-7     ||R_free|| / max(||R_fixed||, ||f_ext||) at convergence
    line_search_halvings      5        step-length halvings tried per Newton iteration
    cutback_factor            0.5      increment multiplier after a failed increment
    growth_factor             1.5      increment multiplier after an easy increment
    easy_iterations           5        iterations counted as easy
    min_step                  1e-4     smallest increment of the load factor before giving up
    linear_solver             "auto"   auto, pardiso, scipy or amg-cg (see linsolve)
    krylov_rtol               1e-8     tightest relative tolerance of Krylov solves; each
                                       Newton iteration asks only for what it can use
                                       (see ``_forcing``), at most 1e-2
    predictor                 True     extrapolate the converged path
    predictor_order           2        degree of the extrapolating polynomial (1 or 2)
    tangent_reuse_ratio       0.05     keep the last tangent (modified Newton) while an
                                       iteration cut the residual by this factor or more
                                       (with amg-cg only for a last iteration);
                                       0 assembles a tangent at every iteration
    ========================  =======  ===================================================
    """

    steps: int = 10
    max_iterations: int = 25
    residual_rtol: float = 1e-7
    line_search_halvings: int = 5
    cutback_factor: float = 0.5
    growth_factor: float = 1.5
    easy_iterations: int = 5
    min_step: float = 1e-4
    linear_solver: str = "auto"
    krylov_rtol: float = 1e-8
    predictor: bool = True
    predictor_order: int = 2
    tangent_reuse_ratio: float = 0.05

    def __post_init__(self):
        check_min_int("steps", self.steps, 1)
        check_min_int("max_iterations", self.max_iterations, 1)
        check_range("residual_rtol", self.residual_rtol, 0.0, 1.0, low_open=True, high_open=True)
        check_min_int("line_search_halvings", self.line_search_halvings, 0)
        check_range("cutback_factor", self.cutback_factor, 0.0, 1.0, low_open=True, high_open=True)
        check_range("growth_factor", self.growth_factor, 1.0, 10.0)
        check_min_int("easy_iterations", self.easy_iterations, 0)
        check_range("predictor_order", check_min_int("predictor_order", self.predictor_order, 1), 1, 2)
        check_range("min_step", self.min_step, 0.0, 1.0, low_open=True)
        check_range("krylov_rtol", self.krylov_rtol, 0.0, 1.0, low_open=True, high_open=True)
        check_range("tangent_reuse_ratio", self.tangent_reuse_ratio, 0.0, 1.0, high_open=True)
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}")


@dataclass(frozen=True, kw_only=True)
class StepResult:
    """One converged increment.

    Attributes
    ----------
    load_factor : float
    displacement_m : ndarray (n_dofs,)
        Global displacement vector, m (DOF 3 n + i, see MechanicalSystem).
    reactions_n : dict
        ``reactions_n[body][boundary]`` = force (3,) applied to that boundary, N.
    iterations : int
        Newton iterations of the increment.
    nominal : bool
        True on the nominal load levels k / steps.
    """

    load_factor: float
    displacement_m: np.ndarray
    reactions_n: dict
    iterations: int
    nominal: bool


@dataclass(frozen=True, kw_only=True)
class SolveResult:
    """All converged increments and the solver statistics."""

    steps: list[StepResult]
    newton_iterations: int
    cutbacks: int
    linear_solver: str
    seconds: float
    stats: dict = field(default_factory=dict)

    @property
    def nominal_steps(self) -> list[StepResult]:
        """The converged states on the nominal load levels."""
        return [step for step in self.steps if step.nominal]


class _Diverged(Exception):
    pass


def _norm_free(R, free):
    return float(np.linalg.norm(R[free]))


def _tangent_system(system, u, lam, stats):
    start = time.perf_counter()
    R, K = system.residual_and_tangent(u, lam)
    stats["assembly_s"] += time.perf_counter() - start
    return R, K


def _linear_solve(linear, K, rhs, stats, rtol=None):
    start = time.perf_counter()
    du = linear.solve(K, rhs, rtol=rtol)
    stats["linear_s"] += time.perf_counter() - start
    return du


def _tangent_predictor(system, u_last, lam, linear, stats):
    """First iterate from the tangent at the last converged state: K_ff du_f = -R_f - K_fc du_c."""
    R, K = _tangent_system(system, u_last, lam, stats)
    du = np.zeros_like(u_last)
    du[system.fixed] = system.prescribed(lam)[system.fixed] - u_last[system.fixed]
    rhs = -R - K @ du
    rhs[system.fixed] = 0.0
    du += _linear_solve(linear, _constrain(K, system.fixed), rhs, stats, rtol=1e-3)
    for alpha in (1.0, 0.5, 0.25):
        trial = u_last + alpha * du
        trial[system.fixed] = system.prescribed(lam)[system.fixed]
        try:
            return trial, system.residual(trial, lam)
        except InvertedElementError:
            continue
    raise _Diverged("the tangent predictor inverts elements")


def _newton(system, u, lam, settings, linear, stats, *, tangent_predictor=False, start_residual=None,
            memory=None):
    """Equilibrium at ``lam`` from ``u`` (whose residual ``start_residual`` may be known):
    (u, iterations, R(u)).

    An iteration that cut the relative residual by ``settings.tangent_reuse_ratio`` or more
    lets the next one keep its tangent (modified Newton, which then contracts by about
    that factor again): no assembly, and the factorising linear solver only substitutes.
    With a Krylov solver (amg-cg) a kept tangent costs a whole Krylov solve for a linear
    instead of a quadratic contraction (kept whenever the ratio allowed, the 40 x 40 x 14
    mixed block took 37 Newton iterations and 97 s against 25 and 85 s), so there it is
    kept only when the contraction predicts that this iteration reaches the target, and
    not right after the predictor: the contraction of that first iteration says little
    about the next one (80 x 80 x 28 block with a trial cubic predictor, load 0.5: kept after
    r1 / r0 = 2e-3, the next iteration contracted by 1.6e-2 only and the step needed a third).

    Newton's constant C of r' = C r^2 (relative residuals) sets how accurately each linear
    solve must be (``_forcing``). From the predictor's residual r0 (a smooth extrapolation
    error) the first iteration contracts far more than from later iterates, so r1 / r0^2
    underestimates C for the rest of the step. ``memory`` (a dict kept across the load
    steps) holds C measured from a later pair of fresh-tangent iterations whose linear
    error was negligible; later iterations use it. On the 80 x 80 x 28 block, step 2:
    r0 = 0.44, r1 = 2.2e-3, r2 = 5.6e-6 (relative), so r1 / r0^2 = 0.011 but r2 / r1^2 = 1.15;
    with the first the second solve was asked for 4.5e-6 (41 CG iterations, 63 s), with the
    carried C for 7.2e-5 (32 iterations, 29 s), for about the same r2 (1.2e-5 against
    9.1e-6 N; a third iteration was needed either way).
    """
    memory = {} if memory is None else memory
    reuse_ratio = settings.tangent_reuse_ratio
    substitutes = getattr(linear, "keeps_factor", False)
    free = ~system.fixed
    if tangent_predictor:
        u, R = _tangent_predictor(system, u, lam, linear, stats)
    else:
        u = u.copy()
        u[system.fixed] = system.prescribed(lam)[system.fixed]
        R = system.residual(u, lam) if start_residual is None else start_residual
    K = None            # the constrained tangent of the last iteration
    fresh = None        # relative residual where the last fresh tangent was assembled
    quadratic = 1.0     # Newton constant C of r' = C r^2 (relative residuals)
    relative = reused = None
    linear_error = None  # relative residual the last linear solve was allowed to leave
    for iteration in range(settings.max_iterations + 1):
        scale = max(np.linalg.norm(R[system.fixed]), lam * np.linalg.norm(system.external_force), 1e-300)
        norm = _norm_free(R, free)
        LOG.debug("load factor %.6g, iteration %d: |R_free| = %.3e N (target %.3e N)%s",
                  lam, iteration, norm, settings.residual_rtol * scale, " (tangent kept)" if reused else "")
        if not np.isfinite(norm):
            raise _Diverged("non-finite residual")
        if norm <= settings.residual_rtol * scale:
            return u, iteration + int(tangent_predictor), R
        if iteration == settings.max_iterations:
            break
        previous, relative = relative, norm / scale
        contraction = None if previous is None else relative / previous
        if fresh is not None and not reused:
            quadratic = min(1.0, relative / fresh ** 2)
            if linear_error <= 0.1 * relative:   # this residual is Newton's own r' = C r^2
                memory["quadratic"] = relative / fresh ** 2
        reused = (K is not None and contraction is not None and contraction <= reuse_ratio
                  and (substitutes or (iteration >= 2 and contraction * relative <= settings.residual_rtol)))
        if reused:
            expected = contraction * relative
        else:
            _, tangent = _tangent_system(system, u, lam, stats)
            K = _constrain(tangent, system.fixed)
            # past the predictor's residual, Newton's constant is the one measured before
            constant = memory.get("quadratic", quadratic) if iteration > 0 else quadratic
            fresh, expected = relative, constant * relative ** 2
        rhs = -R
        rhs[system.fixed] = 0.0
        eta = _forcing(relative, expected, settings)
        linear_error = eta * relative
        du = _linear_solve(linear, K, rhs, stats, rtol=eta)
        u, R = _line_search(system, u, du, R, lam, settings)
    raise _Diverged(f"no convergence in {settings.max_iterations} iterations")


def _forcing(relative, expected, settings):
    """Relative tolerance of an inexact (Krylov) Newton solve at the relative residual
    ``relative``.

    The iteration reaches at best the relative residual ``expected`` (C r^2 for a fresh
    tangent; q r for a kept tangent that last contracted by q) and need not go below the
    target t, so the linear error eta r may be a tenth of max(expected, t):
    eta = 0.1 max(expected, t) / r.
    """
    eta = 0.1 * max(expected, settings.residual_rtol) / relative
    return float(np.clip(eta, settings.krylov_rtol, 1e-2))


def _line_search(system, u, du, R, lam, settings):
    """Step length alpha on the slope s(alpha) = du . R(u + alpha du) (free DOFs).

    alpha = 1 is taken when |s(1)| <= 0.8 |s(0)| or the residual norm decreases;
    otherwise alpha follows from linear interpolation of s (halving where det F <= 0).
    """
    free = ~system.fixed
    slope0 = float(du[free] @ R[free])
    norm0 = _norm_free(R, free)
    alpha, best = 1.0, None
    for _ in range(settings.line_search_halvings + 1):
        trial = u + alpha * du
        try:
            R_trial = system.residual(trial, lam)
        except InvertedElementError:
            alpha *= 0.5
            continue
        slope = float(du[free] @ R_trial[free])
        norm = _norm_free(R_trial, free)
        if not np.isfinite(norm):
            alpha *= 0.5
            continue
        if abs(slope) <= 0.8 * abs(slope0) or norm < norm0:
            return trial, R_trial
        if best is None or abs(slope) < best[0]:
            best = (abs(slope), trial, R_trial)
        alpha = alpha * slope0 / (slope0 - slope) if slope0 * slope < 0 else alpha * 0.5
        alpha = float(np.clip(alpha, 0.05, 1.0))
    if best is None:
        raise _Diverged("inverted elements (det F <= 0) along the whole line search")
    return best[1], best[2]


def _predict(system, history, lam_next):
    """Start of the next increment and its residual: the converged path extrapolated
    (Lagrange polynomial through the last two or three states), else the last state
    (residual None)."""
    lams = [lam for lam, _ in history]
    guess = np.zeros_like(history[-1][1])
    for j, (lam_j, u_j) in enumerate(history):
        weight = np.prod([(lam_next - lam_m) / (lam_j - lam_m) for m, lam_m in enumerate(lams) if m != j])
        guess += weight * u_j
    guess[system.fixed] = system.prescribed(lam_next)[system.fixed]
    try:
        return guess, system.residual(guess, lam_next)
    except InvertedElementError:
        return history[-1][1], None


@serial_openblas()
def solve_system(system: MechanicalSystem, settings: SolverSettings = SolverSettings(), *,
                 progress: bool | None = None) -> SolveResult:
    """Push the load factor from 0 to 1 and return every converged increment.

    Parameters
    ----------
    system : MechanicalSystem
    settings : SolverSettings
    progress : bool or None
        tqdm progress bar; None shows it only when stderr is a terminal.

    Raises
    ------
    SolveError
        When the increment falls below ``settings.min_step``; names the load factor reached.
    """
    from tqdm import tqdm

    clock = time.perf_counter()
    linear = make_linear_solver(settings.linear_solver, n_dofs=system.n_dofs, coordinates=system.coordinates,
                                krylov_rtol=settings.krylov_rtol)
    stats = {"assembly_s": 0.0, "linear_s": 0.0}
    nominal = 1.0 / settings.steps
    lam, step, u = 0.0, nominal, np.zeros(system.n_dofs)
    history = [(0.0, u)]
    steps: list[StepResult] = []
    total_iterations = cutbacks = 0
    memory: dict = {}   # Newton's quadratic constant, measured once and kept across the steps
    bar = tqdm(total=settings.steps, disable=None if progress is None else not progress, desc="load steps")
    try:
        while lam < 1.0 - 1e-12:
            next_level = (np.floor(lam / nominal + 1e-9) + 1.0) * nominal
            target = min(lam + step, next_level, 1.0)
            if next_level - target < 1e-9 * nominal:
                target = min(next_level, 1.0)
            extrapolate = settings.predictor and len(history) > 1
            start, start_residual = _predict(system, history, target) if extrapolate else (u, None)
            try:
                u_new, iterations, R_new = _newton(system, start, target, settings, linear, stats,
                                                   tangent_predictor=settings.predictor and start is u,
                                                   start_residual=start_residual, memory=memory)
            except (_Diverged, InvertedElementError, LinearSolveError) as error:
                LOG.info("increment %.6g -> %.6g failed (%s); cutting back", lam, target, error)
                cutbacks += 1
                step = (target - lam) * settings.cutback_factor
                if step < settings.min_step:
                    result = _result(steps, total_iterations, cutbacks, linear, clock, stats)
                    raise SolveError(f"load stepping stopped at load factor {lam:.6g} (last converged state): "
                                     f"increment {step:.3g} < min_step {settings.min_step:g} "
                                     f"after: {error}", result) from None
                continue
            total_iterations += iterations
            reactions = system.reactions(u_new, target, residual=R_new)  # before commits change terms
            for term in system.terms:
                term.commit(u_new)
            on_level = abs(target - next_level) < 1e-9 * nominal or target >= 1.0
            lam, u = float(target), u_new
            history = (history + [(lam, u)])[-settings.predictor_order - 1:]
            steps.append(StepResult(load_factor=lam, displacement_m=u, reactions_n=reactions,
                                    iterations=iterations, nominal=on_level))
            LOG.info("load factor %.6g converged in %d iterations (%.1f s)", lam, iterations,
                     time.perf_counter() - clock)
            if on_level:
                bar.update(1)
            if iterations <= settings.easy_iterations:
                step = min(step * settings.growth_factor, nominal)
    finally:
        bar.close()
    return _result(steps, total_iterations, cutbacks, linear, clock, stats)


def _result(steps, iterations, cutbacks, linear, clock, stats):
    stats = dict(stats, **({"krylov_iterations": list(linear.iterations)} if hasattr(linear, "iterations") else {}))
    return SolveResult(steps=list(steps), newton_iterations=iterations, cutbacks=cutbacks,
                       linear_solver=linear.name, seconds=time.perf_counter() - clock, stats=stats)
