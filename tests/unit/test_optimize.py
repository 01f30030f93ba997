"""Complex-RF on standard test functions, against scipy, and its input checks.

Reference minima: Rosenbrock (global 0 at ones; for n = 4 also a local minimum
f = 3.7015... near (-0.776, 0.613, 0.382, 0.146), Shang & Qiu 2006, "A note on the extended
Rosenbrock function", Evol. Comput. 14(1)); sphere (0 at its centre); Himmelblau (0 at four
points, Himmelblau 1972, "Applied nonlinear programming"); a weighted quadratic whose
unconstrained minimum lies outside the box (constrained minimum on the bound, computed by hand).

Tolerances: Complex-RF stops when the complex spans <= tol_x = 1e-6 of the bound width, so x is
known to about 1e-6 x width times the conditioning of the problem. The stated tolerances are
those measured over 20 seeds (in brackets) with a margin of about 10 or more.
"""

import numpy as np
import pytest

from twin.analysis.optimize import SCIPY_METHODS, complex_rf, minimize
from twin.core.errors import ParameterError


def rosenbrock(x):
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def sphere(x):
    return float(np.sum((x - 0.3) ** 2))


def himmelblau(x):
    return float((x[0] ** 2 + x[1] - 11.0) ** 2 + (x[0] + x[1] ** 2 - 7.0) ** 2)


HIMMELBLAU_MINIMA = np.array(
    [[3.0, 2.0], [-2.805118, 3.131312], [-3.779310, -3.283186], [3.584428, -1.848126]]
)

_Q_CENTRE = np.array([1.5, 0.3, -0.2])
_Q_WEIGHT = np.array([1.0, 2.0, 3.0])


def bound_quadratic(x):
    """Minimum in [0, 1]^3 at (1, 0.3, 0): two coordinates on a bound, f = 0.25 + 0.12."""
    return float(np.sum(_Q_WEIGHT * (x - _Q_CENTRE) ** 2))


# name: fun, bounds, x*, f*, x0, tol on f, tol on |x - x*|_inf  [measured worst of 20 seeds]
PROBLEMS = {
    "rosenbrock-2d": (rosenbrock, [(-2.0, 2.0)] * 2, np.ones(2), 0.0, [-1.2, 1.0], 1e-6, 5e-3),
    # [2.2e-8, 3.0e-4]
    "sphere-3d": (sphere, [(-5.0, 5.0)] * 3, np.full(3, 0.3), 0.0, [4.0, -4.0, 2.0], 1e-8, 1e-4),
    # [1.2e-10, 9.1e-6]
    "quadratic-on-bound": (
        bound_quadratic,
        [(0.0, 1.0)] * 3,
        np.array([1.0, 0.3, 0.0]),
        0.37,
        [0.2, 0.8, 0.6],
        1e-10,
        2e-5,
    ),
    # [2.6e-12, 1.1e-6]
    "himmelblau": (himmelblau, [(-5.0, 5.0)] * 2, None, 0.0, [0.0, 0.0], 1e-6, 1e-3),
    # [1.0e-8, 1.9e-5]
}


def _x_star(name, x):
    x_star = PROBLEMS[name][2]
    if x_star is None:  # Himmelblau: the nearest of its four minima
        x_star = HIMMELBLAU_MINIMA[np.argmin(np.abs(HIMMELBLAU_MINIMA - x).max(axis=1))]
    return x_star


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_reaches_known_minimum(name, seed):
    fun, bounds, _, f_star, _, tol_f, tol_x = PROBLEMS[name]
    res = complex_rf(fun, bounds, rng=np.random.default_rng(seed), max_evals=20_000)
    assert res.success, res.message
    assert res.fun - f_star <= tol_f
    assert np.max(np.abs(res.x - _x_star(name, res.x))) <= tol_x
    assert res.nfev <= 20_000 and res.nit == res.history.size


def test_rosenbrock_4d_ends_at_a_known_minimum():
    # Complex-RF is a local method: from some random complexes it settles in the local minimum
    # of the 4-D Rosenbrock function (2 of 20 seeds; here seed 2). Every run must end at one of
    # the two known minima, and most at the global one.
    f_local, x_local = 3.7015, np.array([-0.7757, 0.6131, 0.3821, 0.1460])
    n_global = 0
    for seed in range(6):
        res = complex_rf(
            rosenbrock,
            [(-2.0, 2.0)] * 4,
            rng=np.random.default_rng(seed),
            x0=[-1.2, 1.0, -1.2, 1.0],
            max_evals=30_000,
        )
        assert res.success, res.message
        if res.fun < 1e-6:  # global: worst of 20 seeds f = 1.2e-8, |x - 1| = 1.9e-4
            n_global += 1
            assert np.max(np.abs(res.x - 1.0)) <= 3e-3
        else:
            assert res.fun == pytest.approx(f_local, abs=1e-4)
            assert np.max(np.abs(res.x - x_local)) <= 1e-3
    assert n_global >= 5


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_final_value_matches_scipy_from_same_start(name):
    # Same start for all: x0 is the first point of the initial complex and the start of the
    # scipy local methods. Complex-RF must do at least as well as the best of Nelder-Mead,
    # L-BFGS-B and differential evolution, within the problem's f tolerance. (On the
    # quadratic with its minimum on the bound, scipy's bounded Nelder-Mead stalls at
    # f - f* = 0.18; L-BFGS-B and differential evolution find it.)
    fun, bounds, _, f_star, x0, tol_f, _ = PROBLEMS[name]
    ours = minimize(fun, x0, bounds, method="complex-rf", rng=np.random.default_rng(0))
    theirs = [
        minimize(fun, x0, bounds, method="nelder-mead"),
        minimize(fun, x0, bounds, method="l-bfgs-b"),
        minimize(fun, x0, bounds, method="differential-evolution", rng=np.random.default_rng(0)),
    ]
    best_scipy = min(r.fun for r in theirs)
    assert ours.success, ours.message
    assert ours.fun <= best_scipy + tol_f
    assert ours.fun - f_star <= tol_f


def test_same_seed_same_result_bit_for_bit():
    def run(seed):
        return complex_rf(rosenbrock, [(-2.0, 2.0)] * 3, rng=np.random.default_rng(seed))

    a, b, c = run(7), run(7), run(8)
    assert a.x.tobytes() == b.x.tobytes()
    assert a.fun == b.fun and a.nfev == b.nfev and a.nit == b.nit
    assert a.history.tobytes() == b.history.tobytes()
    assert a.x.tobytes() != c.x.tobytes()


def test_every_trial_point_inside_bounds():
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 0.5])
    seen = []

    def f(x):
        seen.append(x)
        return float(np.sum((x - np.array([2.0, -3.0])) ** 2))  # minimum at the corner (1, -1)

    res = complex_rf(f, np.column_stack([lo, hi]), rng=np.random.default_rng(3))
    pts = np.array(seen)
    assert np.all(pts >= lo) and np.all(pts <= hi)
    assert len(seen) == res.nfev
    np.testing.assert_allclose(res.x, [1.0, -1.0], atol=1e-6)


def test_without_forgetting_best_value_never_increases():
    # gamma = 0 is plain Complex-R: only the worst point is ever replaced, so the best value
    # of the complex is monotone.
    res = complex_rf(himmelblau, [(-5.0, 5.0)] * 2, rng=np.random.default_rng(1), gamma=0.0)
    assert np.all(np.diff(res.history) <= 0.0)


def test_forgetting_factor_discards_a_lucky_evaluation():
    # Guards the forgetting principle: one glitched evaluation (the very first, at x0, reads
    # 100 too low, as a lucky noisy sample can) stays the best point of a plain Complex-R for
    # ever, so gamma = 0 returns x0. With gamma > 0 its value is worsened each iteration
    # relative to the spread of the complex until it is replaced, and the true minimum is
    # found. (On additive Gaussian noise we measured no systematic gain from gamma = 0.3 on
    # a sphere, so no such claim is tested.)
    def glitchy():
        calls = [0]

        def f(x):
            calls[0] += 1
            return float(np.sum((x - 1.0) ** 2)) - (100.0 if calls[0] == 1 else 0.0)

        return f

    x0 = [-4.0, -4.0]
    for seed in range(4):
        plain = complex_rf(
            glitchy(),
            [(-5, 5)] * 2,
            rng=np.random.default_rng(seed),
            x0=x0,
            gamma=0.0,
            max_evals=2000,
        )
        rf = complex_rf(
            glitchy(),
            [(-5, 5)] * 2,
            rng=np.random.default_rng(seed),
            x0=x0,
            gamma=0.3,
            max_evals=2000,
        )
        np.testing.assert_array_equal(plain.x, x0)
        assert rf.success
        # complex size at convergence: tol_x x width = 1e-5; x0 is 5 away
        np.testing.assert_allclose(rf.x, [1.0, 1.0], atol=1e-4)


def test_non_finite_objective_counts_as_worst():
    def f(x):
        return float("nan") if x[0] < -1.0 else float(np.sum((x - 1.0) ** 2))

    res = complex_rf(f, [(-5.0, 5.0)] * 2, rng=np.random.default_rng(0))
    assert res.success
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-4)  # complex size 1e-5 at the end


def test_callback_sees_each_iteration_and_can_stop():
    calls = []

    def cb(info):
        calls.append((info.nit, info.fun))
        return info.nit >= 10

    res = complex_rf(sphere, [(-5.0, 5.0)] * 2, rng=np.random.default_rng(0), callback=cb)
    assert res.nit == 10 and not res.success and res.status == 3
    assert [c[0] for c in calls] == list(range(1, 11))
    assert calls[-1][1] == res.history[-1]


@pytest.mark.parametrize("method", ["complex-rf", "differential-evolution", *SCIPY_METHODS])
def test_minimize_switch_gives_one_result_type(method):
    res = minimize(
        sphere, [1.0, -1.0], [(-2.0, 2.0)] * 2, method=method, rng=np.random.default_rng(0)
    )
    for key in ("x", "fun", "nfev", "nit", "success", "message", "history", "method"):
        assert key in res
    assert res.method == method
    assert res.fun == pytest.approx(sphere(res.x), abs=0.0)
    assert res.fun <= 1e-6, (method, res.fun)
    assert res.nfev > 0 and res.history.ndim == 1


def test_minimize_scipy_callback_can_stop():
    res = minimize(
        rosenbrock,
        [-1.2, 1.0],
        [(-2.0, 2.0)] * 2,
        method="nelder-mead",
        callback=lambda info: info.nit >= 5,
    )
    assert not res.success and res.status == 3 and res.history.size == 5


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bounds": [1.0, 2.0]}, "bounds has shape"),
        ({"bounds": [(0.0, 1.0, 2.0)]}, "bounds has shape"),
        ({"bounds": [(0.0, 1.0), (2.0, 2.0)]}, r"bounds\[1\].*lower bound must be < upper"),
        ({"bounds": [(0.0, np.inf)]}, r"bounds\[0\].*finite"),
        ({"bounds": [("a", 1.0)]}, "bounds"),
        ({"rng": 0}, "rng = 0.*Generator"),
        ({"rng": np.random.RandomState(0)}, "rng"),
        ({"x0": [0.5]}, "x0 has 1 components"),
        ({"x0": [0.5, 3.0]}, r"x0\[1\] = 3.0: outside bounds"),
        ({"n_points": 2}, "n_points = 2"),
        ({"max_evals": 3}, "max_evals = 3"),
        ({"max_evals": 100.0}, "max_evals = 100.0: expected an integer"),
        ({"alpha": 0.0}, "alpha = 0.0"),
        ({"gamma": -0.1}, "gamma = -0.1"),
        ({"tol_x": float("nan")}, "tol_x"),
        ({"random_factor": -1.0}, "random_factor"),
    ],
)
def test_complex_rf_rejects_bad_input(kwargs, match):
    args = {"bounds": [(0.0, 1.0), (-1.0, 1.0)], "rng": np.random.default_rng(0)} | kwargs
    with pytest.raises(ParameterError, match=match):
        complex_rf(sphere, **args)


def test_non_scalar_objective_rejected():
    with pytest.raises(ParameterError, match="objective returned shape"):
        complex_rf(lambda x: x, [(0.0, 1.0)] * 2, rng=np.random.default_rng(0))


def test_minimize_rejects_unknown_method_and_missing_rng():
    with pytest.raises(ParameterError, match="method = 'bfgs-ish': unknown"):
        minimize(sphere, [0.0], [(-1.0, 1.0)], method="bfgs-ish")
    with pytest.raises(ParameterError, match="rng = None"):
        minimize(sphere, [0.0], [(-1.0, 1.0)], method="complex-rf")
    with pytest.raises(ParameterError, match="rng = None"):
        minimize(sphere, [0.0], [(-1.0, 1.0)], method="differential-evolution")
    assert issubclass(ParameterError, ValueError)
