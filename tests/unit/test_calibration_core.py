"""Calibration core: recover known parameters of a stand-in servo model from noisy data.

Stand-in model: a first-order position servo with a rate limit,
``x' = clip(K (x_cmd - x), -v_max, v_max)``, explicit Euler at the data step. The same
discretisation generates and fits the data, so the only error is the seeded position noise.

Tolerance on each parameter: 5 standard errors of the least-squares estimate, from the
Gauss-Newton covariance ``sigma^2 (J^T J)^-1`` with J the finite-difference sensitivity of the
simulated position at the true parameters (the Cramér-Rao bound for white Gaussian noise). The
fitted values lie within 1.5 standard errors (also over 40 Complex-RF seeds, and within 1.6
for 12 other noise draws); 5 leaves room for other noise draws.
Both optimisers must also agree with each other to 0.2 standard errors (the same least-squares
minimum; the optimisers' own resolution is below 0.01 standard error).
"""

import json

import numpy as np
import pytest

from twin.analysis.calibration import (
    CSV_COLUMNS,
    CalibrationData,
    CalibrationResult,
    ParameterSpec,
    fit,
    rms_error,
)
from twin.core.errors import ParameterError, TwinError

GAIN_1_S = 20.0  # K, bandwidth 3.2 Hz
RATE_LIMIT_M_S = 0.05  # v_max
DT_S = 0.004  # K dt = 0.08: Euler is well resolved (and the same in data and fit)
HOLD_S = 1.2  # the longest slew (38 mm at v_max: 0.76 s) plus 9 time constants 1/K
LEVELS_M = [0.0, 0.010, -0.020, 0.004, 0.030, -0.008, -0.030, 0.0]  # both signs, 4 - 60 mm
NOISE_M = 20e-6


def servo(time_s, command_m, gain_1_s, rate_limit_m_s):
    """Rate-limited first-order servo, explicit Euler on the sample grid, x(0) = 0."""
    c = command_m.tolist()
    dt = np.diff(time_s).tolist()
    x = 0.0
    out = [0.0] * len(c)
    for i in range(1, len(c)):
        v = min(max(gain_1_s * (c[i - 1] - x), -rate_limit_m_s), rate_limit_m_s)
        x += v * dt[i - 1]
        out[i] = x
    return np.array(out)


def simulate(params, data):
    return servo(data.time_s, data.position_command_m, params["gain_1_s"], params["rate_limit_m_s"])


@pytest.fixture(scope="module")
def recording():
    t = np.arange(0.0, len(LEVELS_M) * HOLD_S, DT_S)
    cmd = np.array(LEVELS_M)[np.minimum((t / HOLD_S).astype(int), len(LEVELS_M) - 1)]
    x = servo(t, cmd, GAIN_1_S, RATE_LIMIT_M_S)
    noise = NOISE_M * np.random.default_rng(42).standard_normal(t.size)
    force = 1e3 * np.sin(t)
    return CalibrationData.from_arrays(t, cmd, x + noise, force)


@pytest.fixture(scope="module")
def standard_error(recording):
    """Standard errors of (K, v_max) of the least-squares fit, see the module docstring."""
    p = np.array([GAIN_1_S, RATE_LIMIT_M_S])
    cols = []
    for i in range(2):
        h = p[i] * 1e-5
        up, dn = p.copy(), p.copy()
        up[i] += h
        dn[i] -= h
        t, c = recording.time_s, recording.position_command_m
        cols.append((servo(t, c, *up) - servo(t, c, *dn)) / (2 * h))
    jac = np.column_stack(cols)
    return NOISE_M * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))  # [1/s, m/s]: 0.036, 2.2e-6


def specs():
    # log scale: K and v_max are only known to a decade or two a priori.
    # start 30 % below the true gain and 40 % above the true rate limit
    return [
        ParameterSpec("gain_1_s", 1.0, 200.0, 14.0, "1/s", "servo gain K", log_scale=True),
        ParameterSpec("rate_limit_m_s", 0.005, 0.5, 0.07, "m/s", "rate limit", log_scale=True),
    ]


# Complex-RF with 3 n = 6 points: with Box's 2 n = 4, 5 of 40 seeds settle on the flat region
# of the cost where the rate limit never acts (v_max above ~0.12 m/s, cost independent of it;
# best K there 3.1 1/s, RMS 2.65 mm); with 6 points 0 of 40 (see fit's notes).
CRF_OPTIONS = {"n_points": 6}


@pytest.fixture(scope="module")
def fits(recording):
    return {
        "complex-rf": fit(
            simulate, recording, specs(), rng=np.random.default_rng(0), **CRF_OPTIONS
        ),
        # Nelder-Mead's default fatol 1e-4 is absolute, in metres here: far too loose
        "nelder-mead": fit(
            simulate, recording, specs(), method="nelder-mead", xatol=1e-7, fatol=1e-12
        ),
    }


@pytest.mark.parametrize("method", ["complex-rf", "nelder-mead"])
def test_recovers_parameters_within_five_standard_errors(fits, standard_error, method):
    res = fits[method]
    assert res.success, res.message
    assert res.method == method
    err = np.array(
        [res.params["gain_1_s"] - GAIN_1_S, res.params["rate_limit_m_s"] - RATE_LIMIT_M_S]
    )
    assert np.all(np.abs(err) <= 5.0 * standard_error), err / standard_error
    # residual is the noise: RMS within 10 % of sigma (sampling spread of the RMS is 1.6 %)
    assert res.rms_error_m == pytest.approx(NOISE_M, rel=0.1)
    assert res.initial_rms_error_m > 50.0 * res.rms_error_m  # measured 136x
    assert res.cost_m == res.rms_error_m  # no weights
    assert res.n_failed == 0


@pytest.mark.parametrize("seed", [2, 4])  # 2 and 4 land on the plateau with 4 points
def test_complex_rf_recovers_parameters_for_other_seeds(recording, standard_error, seed):
    res = fit(simulate, recording, specs(), rng=np.random.default_rng(seed), **CRF_OPTIONS)
    err = np.array(
        [res.params["gain_1_s"] - GAIN_1_S, res.params["rate_limit_m_s"] - RATE_LIMIT_M_S]
    )
    assert np.all(np.abs(err) <= 5.0 * standard_error), err / standard_error


def test_multistart_keeps_the_best_run(recording, standard_error):
    res = fit(simulate, recording, specs(), rng=np.random.default_rng(2), n_starts=2)
    assert abs(res.params["gain_1_s"] - GAIN_1_S) <= 5.0 * standard_error[0]
    assert res.nfev > 2 * 5  # two runs of at least one initial complex each


def test_optimisers_agree_on_the_least_squares_minimum(fits, standard_error):
    a, b = fits["complex-rf"].params, fits["nelder-mead"].params
    diff = np.array([a["gain_1_s"] - b["gain_1_s"], a["rate_limit_m_s"] - b["rate_limit_m_s"]])
    assert np.all(np.abs(diff) <= 0.2 * standard_error), diff / standard_error


def test_result_arrays_consistent(fits, recording):
    res = fits["complex-rf"]
    np.testing.assert_array_equal(res.residual_m, recording.position_m - res.simulated_m)
    np.testing.assert_array_equal(res.simulated_m, simulate(res.params, recording))
    np.testing.assert_array_equal(res.initial_simulated_m, simulate(res.initial_params, recording))
    assert res.initial_params == {"gain_1_s": 14.0, "rate_limit_m_s": 0.07}
    assert rms_error(res.simulated_m, recording.position_m) == res.rms_error_m


def test_fit_is_deterministic(recording, fits):
    again = fit(simulate, recording, specs(), rng=np.random.default_rng(0), **CRF_OPTIONS)
    assert again.params == fits["complex-rf"].params
    assert again.nfev == fits["complex-rf"].nfev


def test_failing_simulations_are_bad_points_not_crashes(recording, standard_error):
    def fragile(params, data):
        if params["gain_1_s"] > 60.0:
            raise FloatingPointError("solver diverged")
        if params["rate_limit_m_s"] > 0.2:
            return np.full(data.n_samples, np.nan)
        return simulate(params, data)

    res = fit(fragile, recording, specs(), rng=np.random.default_rng(1), **CRF_OPTIONS)
    assert res.n_failed > 0
    assert abs(res.params["gain_1_s"] - GAIN_1_S) <= 5.0 * standard_error[0]
    assert abs(res.params["rate_limit_m_s"] - RATE_LIMIT_M_S) <= 5.0 * standard_error[1]


def test_simulate_failing_everywhere_raises(recording):
    def broken(params, data):
        raise KeyError("no such parameter")

    with pytest.raises(TwinError, match=r"simulate failed at all .* KeyError") as info:
        fit(broken, recording, specs(), rng=np.random.default_rng(0), max_evals=50)
    assert isinstance(info.value.__cause__, KeyError)


def test_weights_mask_samples(recording, standard_error):
    # corrupt the second half of the record; weight 0 there must hide it completely
    pos = recording.position_m.copy()
    half = recording.n_samples // 2
    pos[half:] += 5e-3
    bad = CalibrationData.from_arrays(
        recording.time_s, recording.position_command_m, pos, recording.force_n
    )
    w = np.ones(recording.n_samples)
    w[half:] = 0.0
    res = fit(simulate, bad, specs(), rng=np.random.default_rng(0), weights=w, **CRF_OPTIONS)
    assert res.cost_m == pytest.approx(NOISE_M, rel=0.1)
    assert res.rms_error_m > 1e-3  # the unweighted error still sees the offset
    # first half only: about sqrt(2) larger standard errors, allow 8
    assert abs(res.params["gain_1_s"] - GAIN_1_S) <= 8.0 * standard_error[0]
    assert abs(res.params["rate_limit_m_s"] - RATE_LIMIT_M_S) <= 8.0 * standard_error[1]


def test_to_dict_is_json_and_plot_writes_png(fits, tmp_path):
    res = fits["complex-rf"]
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["params"] == res.params
    assert d["method"] == "complex-rf" and d["n_samples"] == res.data.n_samples
    assert [p["name"] for p in d["parameters"]] == ["gain_1_s", "rate_limit_m_s"]
    assert not any(p["at_bound"] for p in d["parameters"])
    full = res.to_dict(include_arrays=True)
    assert len(full["residual_m"]) == res.data.n_samples
    out = res.plot(tmp_path / "fit.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert isinstance(res, CalibrationResult)


def test_csv_round_trip_is_exact(recording, tmp_path):
    path = recording.to_csv(tmp_path / "rec.csv")
    assert path.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    back = CalibrationData.from_csv(path)
    for name in CSV_COLUMNS:
        np.testing.assert_array_equal(getattr(back, name), getattr(recording, name))


def test_csv_with_other_column_names_and_extra_columns(tmp_path):
    path = tmp_path / "rig.csv"
    path.write_text(
        "# exported by the rig logger\n"
        "t,valve_v,cmd,lvdt,load\n"
        "0.0,1,0.0,0.0,5\n"
        "0.001,1,0.01,0.0005,6\n"
        "\n"
        "0.002,1,0.01,0.001,7\n"
    )
    cols = {"time_s": "t", "position_command_m": "cmd", "position_m": "lvdt", "force_n": "load"}
    data = CalibrationData.from_csv(path, columns=cols)
    np.testing.assert_array_equal(data.position_m, [0.0, 0.0005, 0.001])
    np.testing.assert_array_equal(data.force_n, [5.0, 6.0, 7.0])


def test_csv_errors(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("time_s,position_m,force_n\n0,0,0\n1,0,0\n")
    with pytest.raises(ParameterError, match=r"'position_command_m'.*present: time_s, position_m"):
        CalibrationData.from_csv(path)
    with pytest.raises(ParameterError, match="unknown field"):
        CalibrationData.from_csv(path, columns={"pos": "position_m"})
    path.write_text("time_s,position_command_m,position_m,force_n\n0,0,0,0\n1,0,oops,0\n")
    with pytest.raises(ParameterError, match="line 3, column 'position_m': 'oops'"):
        CalibrationData.from_csv(path)
    path.write_text("")
    with pytest.raises(ParameterError, match="empty"):
        CalibrationData.from_csv(path)


@pytest.mark.parametrize(
    ("arrays", "match"),
    [
        (([0, 1, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]), r"time_s\[2\].*strictly increasing"),
        (([0, 1, 2], [0, 0], [0, 0, 0], [0, 0, 0]), "position_command_m has 2 samples"),
        (([0, 1, 2], [0, 0, 0], [0, np.nan, 0], [0, 0, 0]), r"position_m\[1\].*finite"),
        (([0, 1, 2], [0, 0, 0], [0, 0, 0], [[0, 0, 0]]), r"force_n has shape \(1, 3\)"),
        (([0], [0], [0], [0]), "time_s has 1 samples"),
    ],
)
def test_data_validation_names_the_field(arrays, match):
    with pytest.raises(ParameterError, match=match):
        CalibrationData(*arrays)


def test_data_is_read_only():
    d = CalibrationData.from_arrays([0.0, 1.0], [0.0, 1.0], [0.0, 0.5])
    with pytest.raises(ValueError, match="read-only"):
        d.position_m[0] = 1.0
    np.testing.assert_array_equal(d.force_n, [0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lower": 1.0, "upper": 1.0, "initial": 1.0}, "upper = 1.0 1/s: must be > lower"),
        ({"lower": 2.0, "upper": 1.0, "initial": 1.5}, "must be > lower"),
        ({"initial": 0.5}, r"initial = 0.5 1/s: must lie strictly inside \(1.0, 10.0\)"),
        ({"initial": 10.0}, "strictly inside"),
        ({"upper": float("inf")}, "upper = inf 1/s: not finite"),
        ({"lower": 0.0, "initial": 1.0, "log_scale": True}, "log_scale needs lower > 0"),
        ({"name": ""}, "name"),
        ({"initial": "3"}, "not a number"),
    ],
)
def test_parameter_spec_validation(kwargs, match):
    args = {"name": "gain_1_s", "lower": 1.0, "upper": 10.0, "initial": 3.0, "unit": "1/s"}
    with pytest.raises(ParameterError, match=match):
        ParameterSpec(**(args | kwargs))


def test_normalised_coordinates():
    lin = ParameterSpec("a_m", -1.0, 3.0, 0.0, "m")
    log = ParameterSpec("k_1_s", 1.0, 1000.0, 10.0, "1/s", log_scale=True)
    assert lin.to_unit(0.0) == 0.25 and lin.from_unit(0.25) == 0.0
    assert log.to_unit(10.0) == pytest.approx(1.0 / 3.0)
    assert log.from_unit(2.0 / 3.0) == pytest.approx(100.0)
    assert log.from_unit(1.0) == 1000.0 and log.from_unit(0.0) == 1.0  # clipped exactly


def test_fit_rejects_bad_arguments(recording):
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="appears twice"):
        fit(simulate, recording, [specs()[0], specs()[0]], rng=rng)
    with pytest.raises(ParameterError, match="specs is empty"):
        fit(simulate, recording, [], rng=rng)
    with pytest.raises(ParameterError, match="weights has shape"):
        fit(simulate, recording, specs(), rng=rng, weights=np.ones(3))
    with pytest.raises(ParameterError, match="weights sum to 0"):
        fit(simulate, recording, specs(), rng=rng, weights=np.zeros(recording.n_samples))
    with pytest.raises(ParameterError, match="method = 'gradient-magic'"):
        fit(simulate, recording, specs(), rng=rng, method="gradient-magic")
    with pytest.raises(ParameterError, match="rng = None"):
        fit(simulate, recording, specs())
    with pytest.raises(ParameterError, match="n_starts = 0"):
        fit(simulate, recording, specs(), rng=rng, n_starts=0)
    with pytest.raises(ParameterError, match="n_starts > 1 needs"):
        fit(simulate, recording, specs(), method="nelder-mead", n_starts=2)
    with pytest.raises(ParameterError, match="expected CalibrationData"):
        fit(simulate, {"time_s": [0, 1]}, specs(), rng=rng)


def test_parameters_at_bounds_are_reported(recording, fits):
    """A search range that excludes the true gain leaves the fit on its upper bound, and the
    result says so (``twin calibrate`` prints it); the free fit sits at no bound."""
    assert fits["complex-rf"].at_bounds() == {}
    narrow = [
        ParameterSpec("gain_1_s", 1.0, 12.0, 6.0, "1/s", "servo gain K", log_scale=True),
        specs()[1],
    ]
    res = fit(simulate, recording, narrow, rng=np.random.default_rng(0), **CRF_OPTIONS)
    assert res.at_bounds() == {"gain_1_s": "upper"}
    assert res.params["gain_1_s"] == pytest.approx(12.0, rel=1e-2)
    assert res.to_dict()["at_bounds"] == {"gain_1_s": "upper"}
