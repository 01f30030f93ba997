r"""Bound-constrained minimisation: the Complex-RF method beside scipy's optimisers.

Complex-RF is Box's complex method [Box1965]_ with a randomisation term (R) and a forgetting
factor (F) added by Krus and Andersson [KA2003]_ and used for robust design optimisation by
Krus and Ölvander [KO]_; it is the default direct-search routine of Hopsan's optimisation
tools [Hopsan]_. It needs no gradients, tolerates noisy and discontinuous objectives, and keeps
every trial point inside the bounds.

Algorithm (one *iteration* = one reflection plus its retractions):

1. ``k`` points (default ``k = max(2 n, n + 2)``) are drawn uniformly in the bounds with the
   caller's seeded :class:`numpy.random.Generator`; ``x0``, when given, replaces the first.
2. Forgetting: every stored objective value is increased by ``k_f (f_max - f_min)`` with
   ``k_f = 1 - (alpha / 2) ** (gamma / k)`` [KA2003]_. A new point enters with its raw value,
   so the older a point, the more it has been worsened relative to the spread of the complex;
   a point that was only "lucky" on a noisy objective is eventually replaced. ``gamma = 0``
   gives ``k_f = 0``, i.e. plain Complex-R.
3. Reflection: the worst point ``x_w`` is reflected through the centroid ``x_c`` of the others,
   ``x_new = x_c + alpha (x_c - x_w)`` (``alpha = 1.3`` after Box), clipped to the bounds.
4. Retraction: while the new point is still the worst (ties count as worst) and fewer than
   ``max_retractions`` retractions were made, the ``r``-th retraction (``r = 1, 2, ...``) moves
   it halfway towards a target that slides from the centroid to the best point ``x_b``,

   .. math::

      x_{new} \leftarrow \tfrac12 \left(x_{new} + \varepsilon_r x_c + (1-\varepsilon_r) x_b\right)
          + R_f\, d\, (u - \tfrac12) \odot (x^u - x^l),

      \varepsilon_r = \left(\frac{n_r}{n_r + r - 1}\right)^{(n_r + r - 1)/n_r},

   with ``n_r = 4`` [KO]_ (``epsilon_1 = 1``: the first retraction is Box's plain halfway
   move), ``u`` uniform in ``[0, 1)^n``, ``R_f`` the randomisation factor (default 0.3) and
   ``d`` the largest spread of the complex along any axis as a fraction of the bound width
   [KA2003]_, then clipped to the bounds. The random term keeps a complex that is collapsing
   onto a line or face able to re-expand.
5. Stop when the complex is small in x (``max_j (max_i x_ij - min_i x_ij)/(x^u_j - x^l_j) <=
   tol_x``), or small in f (raw ``f_max - f_min <= tol_f max(|f_min|, |f_max|)``), or after
   ``max_evals`` evaluations.

The returned point is the best point of the final complex *by its forgotten value* (with
``gamma = 0`` the lowest evaluated value); ``fun`` is its evaluated (raw) objective value.

References
----------
.. [Box1965] M. J. Box, "A new method of constrained optimization and a comparison with other
   methods", The Computer Journal 8(1):42-52, 1965.
.. [KA2003] P. Krus, J. Andersson, "Optimizing optimization for design optimization", Proc. ASME
   DETC 2003, Chicago. Its reference implementation ``complexrf.m`` (J. Andersson, Linköping
   University, 2003) gives the forgetting increment ``k_f``, the randomisation factor 0.3, 30
   retractions at most, and the retraction towards the best point.
.. [KO] P. Krus, J. Ölvander, "Performing robust design optimization by using the Complex-RF
   method": the ``epsilon_r`` weighting of centroid and best point.
.. [Hopsan] Hopsan ``Ops`` library, ``OpsWorkerComplexRF.cpp`` (Linköping University): same
   forgetting increment; convergence on the complex size relative to the bounds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy import optimize as _sopt
from scipy.optimize import OptimizeResult

from twin.core.errors import ParameterError

__all__ = ["SCIPY_METHODS", "OptimizeResult", "complex_rf", "minimize"]

#: scipy.optimize.minimize methods that honour bounds, offered by :func:`minimize`.
SCIPY_METHODS = ("nelder-mead", "powell", "l-bfgs-b", "tnc", "slsqp", "cobyqa", "trust-constr")

# keyword of each scipy method's evaluation budget
_SCIPY_BUDGET_KEY = {
    "nelder-mead": "maxfev",
    "powell": "maxfev",
    "l-bfgs-b": "maxfun",
    "tnc": "maxfun",
    "cobyqa": "maxfev",
    "slsqp": "maxiter",
    "trust-constr": "maxiter",
}

_NR = 4.0  # n_r of the epsilon weighting [KO]


def _check_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``bounds`` (sequence of ``(lower, upper)`` pairs) and split it."""
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"bounds = {bounds!r}: not an (n, 2) array of numbers") from exc
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ParameterError(f"bounds has shape {b.shape}: expected (n, 2) with n >= 1")
    if not np.all(np.isfinite(b)):
        i = int(np.flatnonzero(~np.all(np.isfinite(b), axis=1))[0])
        raise ParameterError(f"bounds[{i}] = {tuple(b[i].tolist())}: bounds must be finite")
    bad = np.flatnonzero(b[:, 0] >= b[:, 1])
    if bad.size:
        i = int(bad[0])
        raise ParameterError(
            f"bounds[{i}] = {tuple(b[i].tolist())}: lower bound must be < upper bound"
        )
    return b[:, 0].copy(), b[:, 1].copy()


def _check_x0(x0: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    try:
        x = np.asarray(x0, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"x0 = {x0!r}: not an array of numbers") from exc
    if x.shape != lo.shape:
        raise ParameterError(f"x0 has {x.size} components: bounds give {lo.size}")
    if not np.all(np.isfinite(x)):
        raise ParameterError(f"x0 = {x.tolist()}: must be finite")
    out = np.flatnonzero((x < lo) | (x > hi))
    if out.size:
        i = int(out[0])
        raise ParameterError(
            f"x0[{i}] = {float(x[i])!r}: outside bounds [{float(lo[i])!r}, {float(hi[i])!r}]"
        )
    return x


def _check_rng(rng: Any, method: str) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng = {rng!r}: method {method!r} is stochastic and needs a seeded "
            "numpy.random.Generator, e.g. numpy.random.default_rng(0)"
        )
    return rng


def _check_number(name: str, value: Any, *, gt: float | None = None, ge: float | None = None):
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} = {value!r}: expected a number")
    v = float(value)
    if not np.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: must be finite")
    if gt is not None and not v > gt:
        raise ParameterError(f"{name} = {value!r}: must be > {gt}")
    if ge is not None and not v >= ge:
        raise ParameterError(f"{name} = {value!r}: must be >= {ge}")
    return v


def _check_int(name: str, value: Any, *, ge: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ParameterError(f"{name} = {value!r}: expected an integer")
    if value < ge:
        raise ParameterError(f"{name} = {value!r}: must be >= {ge}")
    return int(value)


def _scalar(value: Any) -> float:
    """Objective value as a float; non-finite values become +inf (worse than any point)."""
    a = np.asarray(value, dtype=float)
    if a.size != 1:
        raise ParameterError(f"objective returned shape {a.shape}: expected a scalar")
    v = float(a.reshape(()))
    return v if np.isfinite(v) else np.inf


def _spread_x(x: np.ndarray, width: np.ndarray) -> float:
    """Largest extent of the complex along an axis, as a fraction of the bound width [1]."""
    return float(np.max((x.max(axis=0) - x.min(axis=0)) / width))


def _spread_f(f: np.ndarray) -> float:
    """``f_max - f_min`` over the finite values (0 when fewer than two are finite)."""
    ff = f[np.isfinite(f)]
    return float(ff.max() - ff.min()) if ff.size >= 2 else 0.0


def complex_rf(
    fun: Callable[[np.ndarray], float],
    bounds: Sequence[tuple[float, float]] | np.ndarray,
    *,
    rng: np.random.Generator,
    x0: Sequence[float] | np.ndarray | None = None,
    max_evals: int = 5000,
    alpha: float = 1.3,
    gamma: float = 0.3,
    random_factor: float = 0.3,
    n_points: int | None = None,
    max_retractions: int = 30,
    tol_x: float = 1e-6,
    tol_f: float = 1e-12,
    callback: Callable[[OptimizeResult], bool | None] | None = None,
) -> OptimizeResult:
    """Minimise ``fun`` inside box bounds with the Complex-RF method.

    See the module docstring for the algorithm and its sources.

    Parameters
    ----------
    fun : callable
        Objective ``fun(x) -> float`` with ``x`` a float array of shape ``(n,)`` (a copy; it may
        be kept). NaN or infinite values are treated as worse than any finite value.
    bounds : array_like, shape (n, 2)
        ``(lower, upper)`` of each variable, finite, lower < upper; same units as ``x``.
    rng : numpy.random.Generator
        Seeded generator: the only source of randomness (initial complex, retraction noise).
        Same seed and inputs give the same result bit for bit.
    x0 : array_like, shape (n,), optional
        A known point (e.g. the current parameter estimate) used as the first point of the
        initial complex; the others are random.
    max_evals : int
        Budget of objective evaluations (at least ``n_points + 1``).
    alpha : float
        Reflection coefficient (Box: 1.3), > 0.
    gamma : float
        Forgetting factor, >= 0; 0 gives plain Complex-R.
    random_factor : float
        Amplitude ``R_f`` of the retraction noise relative to the complex size, >= 0.
    n_points : int, optional
        Number of points ``k`` of the complex, >= max(n + 1, 3); default ``max(2 n, n + 2)``.
    max_retractions : int
        Retractions allowed per iteration before the new point is kept anyway, >= 0.
    tol_x : float
        Convergence tolerance on the complex size as a fraction of the bound width [1].
    tol_f : float
        Relative convergence tolerance on the spread of the evaluated objective values [1];
        0 disables this test.
    callback : callable, optional
        Called after every iteration with an :class:`OptimizeResult` holding ``x``, ``fun``,
        ``nit``, ``nfev`` of the current best point; returning True stops the run.

    Returns
    -------
    OptimizeResult
        ``x`` best point, ``fun`` its objective value, ``nfev`` evaluations, ``nit``
        iterations, ``success`` (converged in x or f), ``message``, ``status`` (0 converged in
        x, 1 converged in f, 2 evaluation budget used, 3 stopped by callback), ``history``
        (objective value of the best point after each iteration, shape ``(nit,)``), ``method``.

    Raises
    ------
    ParameterError
        Bad bounds, ``x0``, ``rng`` or option values, or an objective that is not scalar.
    """
    lo, hi = _check_bounds(bounds)
    n = lo.size
    width = hi - lo
    rng = _check_rng(rng, "complex-rf")
    k = max(2 * n, n + 2) if n_points is None else _check_int("n_points", n_points, ge=n + 1)
    if k < 3:
        raise ParameterError(f"n_points = {k}: must be >= 3")
    max_evals = _check_int("max_evals", max_evals, ge=k + 1)
    alpha = _check_number("alpha", alpha, gt=0.0)
    gamma = _check_number("gamma", gamma, ge=0.0)
    random_factor = _check_number("random_factor", random_factor, ge=0.0)
    max_retractions = _check_int("max_retractions", max_retractions, ge=0)
    tol_x = _check_number("tol_x", tol_x, ge=0.0)
    tol_f = _check_number("tol_f", tol_f, ge=0.0)
    x_start = None if x0 is None else _check_x0(x0, lo, hi)

    nfev = 0

    def evaluate(x: np.ndarray) -> float:
        nonlocal nfev
        nfev += 1
        return _scalar(fun(x.copy()))

    # initial complex
    x = lo + rng.random((k, n)) * width
    if x_start is not None:
        x[0] = x_start
    f_raw = np.array([evaluate(xi) for xi in x])
    f_eff = f_raw.copy()  # raw value plus the forgetting increments since evaluation

    kf = 1.0 - (alpha / 2.0) ** (gamma / k)
    history: list[float] = []
    nit = 0
    status = 2
    while True:
        if _spread_x(x, width) <= tol_x:
            status = 0
            break
        fr = f_raw[np.isfinite(f_raw)]
        if tol_f > 0.0 and fr.size == k:
            if fr.max() - fr.min() <= tol_f * max(abs(fr.min()), abs(fr.max())):
                status = 1
                break
        if nfev >= max_evals:
            status = 2
            break

        f_eff = f_eff + kf * _spread_f(f_eff)
        w = int(np.argmax(f_eff))
        others = np.arange(k) != w
        xc = x[others].mean(axis=0)
        x_new = np.clip(xc + alpha * (xc - x[w]), lo, hi)
        f_new = evaluate(x_new)
        r = 0
        while r < max_retractions and nfev < max_evals and f_new >= float(np.max(f_eff[others])):
            r += 1
            b_others = np.flatnonzero(others)
            b = int(b_others[np.argmin(f_eff[others])])
            m = _NR + r - 1.0
            eps = (_NR / m) ** (m / _NR)
            # complex size including the current trial point
            x_trial = x.copy()
            x_trial[w] = x_new
            d = _spread_x(x_trial, width)
            noise = random_factor * d * (rng.random(n) - 0.5) * width
            target = eps * xc + (1.0 - eps) * x[b]
            x_new = np.clip(0.5 * (x_new + target) + noise, lo, hi)
            f_new = evaluate(x_new)
        x[w] = x_new
        f_raw[w] = f_new
        f_eff[w] = f_new
        nit += 1
        best = int(np.argmin(f_eff))
        history.append(float(f_raw[best]))
        if callback is not None:
            info = OptimizeResult(x=x[best].copy(), fun=float(f_raw[best]), nit=nit, nfev=nfev)
            if callback(info):
                status = 3
                break

    best = int(np.argmin(f_eff))
    messages = {
        0: "converged: complex size below tol_x",
        1: "converged: spread of objective values below tol_f",
        2: "evaluation budget max_evals used",
        3: "stopped by callback",
    }
    return OptimizeResult(
        x=x[best].copy(),
        fun=float(f_raw[best]),
        nfev=nfev,
        nit=nit,
        success=status in (0, 1),
        status=status,
        message=messages[status],
        history=np.asarray(history, dtype=float),
        method="complex-rf",
    )


class _Tracker:
    """Counts evaluations and remembers the best point of a wrapped objective."""

    def __init__(self, fun: Callable[[np.ndarray], float]) -> None:
        self.fun = fun
        self.nfev = 0
        self.best_f = np.inf
        self.best_x: np.ndarray | None = None

    def __call__(self, x: np.ndarray) -> float:
        self.nfev += 1
        xx = np.array(x, dtype=float)
        f = _scalar(self.fun(xx.copy()))
        if f < self.best_f or self.best_x is None:
            self.best_f, self.best_x = f, xx
        return f


def minimize(
    fun: Callable[[np.ndarray], float],
    x0: Sequence[float] | np.ndarray,
    bounds: Sequence[tuple[float, float]] | np.ndarray,
    *,
    method: str = "complex-rf",
    rng: np.random.Generator | None = None,
    max_evals: int | None = None,
    callback: Callable[[OptimizeResult], bool | None] | None = None,
    **options: Any,
) -> OptimizeResult:
    """Minimise ``fun`` in box bounds with Complex-RF or a scipy optimiser, one result type.

    Parameters
    ----------
    fun : callable
        Objective ``fun(x) -> float``; non-finite values count as +inf.
    x0 : array_like, shape (n,)
        Start point inside the bounds (for Complex-RF: first point of the initial complex; for
        differential evolution: a member of the initial population).
    bounds : array_like, shape (n, 2)
        Finite ``(lower, upper)`` of each variable, lower < upper.
    method : str
        ``"complex-rf"`` (:func:`complex_rf`), ``"differential-evolution"``
        (:func:`scipy.optimize.differential_evolution`) or one of :data:`SCIPY_METHODS`
        (:func:`scipy.optimize.minimize`). Case-insensitive.
    rng : numpy.random.Generator, optional
        Required by the stochastic methods (Complex-RF, differential evolution); ignored by the
        deterministic scipy methods.
    max_evals : int, optional
        Evaluation budget (Complex-RF: ``max_evals``; differential evolution: turned into
        ``maxiter``; scipy: ``maxfev``/``maxfun``, or ``maxiter`` for SLSQP and trust-constr,
        which count iterations). Default: the method's own default.
    callback : callable, optional
        Called after each iteration with an :class:`OptimizeResult` (``x``, ``fun``, ``nit``,
        ``nfev`` of the best point so far); returning True stops the run.
    **options
        Complex-RF: keyword options of :func:`complex_rf`. Differential evolution: keyword
        arguments of :func:`scipy.optimize.differential_evolution`. scipy methods: entries of
        its ``options`` dict (e.g. ``xatol``, ``fatol``, ``ftol``).

    Returns
    -------
    OptimizeResult
        ``x``, ``fun``, ``nfev``, ``nit``, ``success``, ``message``, ``method`` and ``history``
        (best objective value found so far after each iteration). For the scipy methods ``x``
        and ``fun`` are the best point evaluated, which for a well-behaved run is scipy's own
        answer.

    Raises
    ------
    ParameterError
        Unknown method, bad bounds or ``x0``, missing ``rng`` for a stochastic method.
    """
    if not isinstance(method, str):
        raise ParameterError(f"method = {method!r}: expected a string")
    m = method.lower().replace("_", "-")
    lo, hi = _check_bounds(bounds)
    x_start = _check_x0(x0, lo, hi)
    b = np.column_stack([lo, hi])
    if m == "complex-rf":
        kw = dict(options)
        if max_evals is not None:
            kw["max_evals"] = max_evals
        return complex_rf(fun, b, rng=rng, x0=x_start, callback=callback, **kw)  # type: ignore[arg-type]

    tracker = _Tracker(fun)
    history: list[float] = []
    stopped = False

    def _cb(intermediate_result: Any = None) -> None:
        nonlocal stopped
        history.append(float(tracker.best_f))
        if callback is not None and tracker.best_x is not None:
            info = OptimizeResult(
                x=tracker.best_x.copy(), fun=tracker.best_f, nit=len(history), nfev=tracker.nfev
            )
            if callback(info):
                stopped = True
                raise StopIteration

    res: Any = None

    if m == "differential-evolution":
        rng = _check_rng(rng, m)
        kw = dict(options)
        if max_evals is not None:
            popsize = int(kw.get("popsize", 15)) * lo.size
            kw["maxiter"] = max(1, _check_int("max_evals", max_evals, ge=1) // popsize - 1)
        try:
            res = _sopt.differential_evolution(
                tracker, list(map(tuple, b)), rng=rng, x0=x_start, callback=_cb, **kw
            )
        except StopIteration:
            pass
    elif m in SCIPY_METHODS:
        opts = dict(options)
        if max_evals is not None:
            opts[_SCIPY_BUDGET_KEY[m]] = _check_int("max_evals", max_evals, ge=1)
        try:
            res = _sopt.minimize(
                tracker, x_start, method=m, bounds=list(map(tuple, b)), callback=_cb, options=opts
            )
        except StopIteration:
            pass
    else:
        known = ", ".join(("complex-rf", "differential-evolution", *SCIPY_METHODS))
        raise ParameterError(f"method = {method!r}: unknown; expected one of {known}")

    stopped = stopped or res is None
    x_best = tracker.best_x if tracker.best_x is not None else x_start
    return OptimizeResult(
        x=np.clip(np.asarray(x_best, dtype=float), lo, hi),
        fun=float(tracker.best_f),
        nfev=tracker.nfev,
        nit=int(getattr(res, "nit", len(history))),
        success=bool(getattr(res, "success", False)) and not stopped,
        status=3 if stopped else int(getattr(res, "status", 0)),
        message="stopped by callback" if stopped else str(res.message),
        history=np.asarray(history, dtype=float),
        method=m,
    )
