"""Fitting actuator-model parameters to recorded rig data: the model-independent core.

The pieces are kept apart (model / parameter set / data / optimiser):

* :class:`CalibrationData` holds one recording (time, position command, measured position,
  force), validated on construction, read from and written to CSV;
* :class:`ParameterSpec` describes one free parameter: bounds, start value, unit, and whether it
  is searched on a log scale (for parameters that span decades, e.g. gains or leakages);
* :func:`fit` takes any ``simulate(params, data) -> position_m`` callable (the device-under-test
  models plug in here), and minimises the RMS position error with Complex-RF
  (:func:`twin.analysis.optimize.complex_rf`) or a scipy optimiser;
* :class:`CalibrationResult` carries fitted and initial parameters, errors and residual, plots
  them and serialises to JSON.

The optimiser works in normalised coordinates ``u`` in ``[0, 1]`` per parameter:
``p = lower + u (upper - lower)``, or with ``log_scale`` ``p = lower (upper/lower)**u``, so the
optimiser's tolerances and step sizes mean the same for every parameter whatever its unit.

A ``simulate`` that raises (any :class:`Exception`), returns non-finite values or an array of the
wrong length at some parameters is not a crash: that point gets the cost ``failure_cost_m``
(default ten times the peak-to-peak range of the measured and commanded position), worse than
any sensible simulation, and the search goes on. Only when every evaluation fails does
:func:`fit` raise, with the first failure attached.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from twin.analysis.optimize import SCIPY_METHODS, minimize
from twin.core.errors import ParameterError, TwinError, shown

__all__ = [
    "CSV_COLUMNS",
    "CalibrationData",
    "CalibrationResult",
    "ParameterSpec",
    "fit",
    "rms_error",
]

#: Data fields of :class:`CalibrationData`, also the default CSV column names.
CSV_COLUMNS = ("time_s", "position_command_m", "position_m", "force_n")

Simulate = Callable[[dict[str, float], "CalibrationData"], np.ndarray]


@dataclasses.dataclass(frozen=True, eq=False)
class CalibrationData:
    """One recording of the rig used for calibration (SI units, one sample per row).

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Sample times [s], finite and strictly increasing (N >= 2).
    position_command_m : array_like, shape (N,)
        Position command sent to the actuator [m].
    position_m : array_like, shape (N,)
        Measured actuator position [m].
    force_n : array_like, shape (N,)
        Measured load force [N] (used by models with a load input).

    The arrays are stored as read-only float64 copies.

    Raises
    ------
    ParameterError
        A field is not 1-D, has a different length from ``time_s``, is not finite, or the time
        is not strictly increasing; the message names the field.
    """

    time_s: np.ndarray
    position_command_m: np.ndarray
    position_m: np.ndarray
    force_n: np.ndarray

    def __post_init__(self) -> None:
        n = None
        for name in CSV_COLUMNS:
            raw = getattr(self, name)
            try:
                a = np.array(raw, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"CalibrationData.{name}: not an array of numbers") from exc
            if a.ndim != 1:
                raise ParameterError(f"CalibrationData.{name} has shape {a.shape}: expected 1-D")
            if n is None:
                n = a.size
                if n < 2:
                    raise ParameterError(f"CalibrationData.{name} has {n} samples: need >= 2")
            elif a.size != n:
                raise ParameterError(f"CalibrationData.{name} has {a.size} samples: time_s has {n}")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                i = int(bad[0])
                raise ParameterError(
                    f"CalibrationData.{name}[{i}] = {a[i]!r}: must be finite "
                    f"({bad.size} non-finite samples)"
                )
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        dt = np.diff(self.time_s)
        bad = np.flatnonzero(dt <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ParameterError(
                f"CalibrationData.time_s[{i}] = {self.time_s[i]!r} s: time must be strictly "
                f"increasing (previous sample {self.time_s[i - 1]!r} s)"
            )

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.time_s.size)

    @classmethod
    def from_arrays(
        cls,
        time_s: Any,
        position_command_m: Any,
        position_m: Any,
        force_n: Any = None,
    ) -> CalibrationData:
        """Build from arrays [s, m, m, N]; ``force_n`` defaults to zeros (no load recorded)."""
        if force_n is None:
            force_n = np.zeros(np.shape(time_s))
        return cls(time_s, position_command_m, position_m, force_n)

    @classmethod
    def from_csv(
        cls, path: str | Path, columns: Mapping[str, str] | None = None
    ) -> CalibrationData:
        """Read a CSV file with a header row.

        Parameters
        ----------
        path : str or Path
            CSV file: comma separated, first non-comment row is the header; lines starting with
            ``#`` and blank lines are skipped; extra columns are ignored.
        columns : mapping, optional
            CSV column name for each data field, for fields whose column is not named like the
            field, e.g. ``{"position_m": "lvdt_pos_m"}``. Defaults: :data:`CSV_COLUMNS`.

        Raises
        ------
        ParameterError
            Unknown field in ``columns``, a missing column (the message lists those present), a
            value that is not a number, a short row, or invalid data (see the class).
        """
        names = {f: f for f in CSV_COLUMNS}
        for key, col in (columns or {}).items():
            if key not in names:
                raise ParameterError(
                    f"columns[{key!r}]: unknown field; expected one of {', '.join(CSV_COLUMNS)}"
                )
            names[key] = str(col)
        path = Path(path)
        try:
            rows = [
                (lineno, row)
                for lineno, row in enumerate(csv.reader(io.StringIO(_read_text(path))), start=1)
                if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
            ]
        except csv.Error as e:
            raise ParameterError(f"{path}: not a readable CSV file: {e}") from None
        if len(rows) > MAX_CSV_ROWS + 1:
            raise ParameterError(f"{path}: {len(rows) - 1} data rows, at most {MAX_CSV_ROWS}")
        if not rows:
            raise ParameterError(f"{path}: empty CSV file, expected a header row")
        header = [c.strip() for c in rows[0][1]]
        index = {}
        for field, col in names.items():
            if col not in header:
                raise ParameterError(
                    f"{path}: column {col!r} (for {field}) missing; columns present: "
                    f"{', '.join(header)}"
                )
            index[field] = header.index(col)
        values: dict[str, list[float]] = {f: [] for f in CSV_COLUMNS}
        for lineno, row in rows[1:]:
            for field, j in index.items():
                if j >= len(row):
                    raise ParameterError(
                        f"{path}, line {lineno}: {len(row)} values, column {names[field]!r} "
                        f"is number {j + 1}"
                    )
                try:
                    values[field].append(float(row[j]))
                except ValueError:
                    raise ParameterError(
                        f"{path}, line {lineno}, column {names[field]!r}: {shown(row[j])} is "
                        "not a number"
                    ) from None
        return cls(*(values[f] for f in CSV_COLUMNS))

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV with the header :data:`CSV_COLUMNS`; floats are written with ``repr``
        (shortest exact form), so :meth:`from_csv` gives back identical arrays. Returns the
        path."""
        path = Path(path)
        cols = [getattr(self, f).tolist() for f in CSV_COLUMNS]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(CSV_COLUMNS)
            for row in zip(*cols, strict=True):
                w.writerow([repr(v) for v in row])
        return path


#: Limits of a calibration CSV (assumed: 10 kHz for 100 s of a few columns is ~60 MB)
MAX_CSV_BYTES = 256 * 2**20
MAX_CSV_ROWS = 2_000_000


def _read_text(path: Path) -> str:
    """A CSV file's text, refusing what is not a regular file (a pipe or a device could be
    endless), larger than :data:`MAX_CSV_BYTES`, or not text."""
    try:
        if not path.is_file():
            raise ParameterError(f"{path}: not a regular file")
        with path.open("rb") as fh:
            raw = fh.read(MAX_CSV_BYTES + 1)
    except OSError as e:
        raise ParameterError(f"{path}: cannot read: {e.strerror or e}") from None
    if len(raw) > MAX_CSV_BYTES:
        raise ParameterError(f"{path}: larger than {MAX_CSV_BYTES} bytes, not a calibration "
                             "CSV")  # fmt: skip
    if b"\0" in raw:
        raise ParameterError(f"{path}: binary data (NUL bytes), not a CSV text file")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ParameterError(f"{path}: not UTF-8 text (byte {e.start}), not a CSV file") from None


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """One free parameter of a calibration.

    Parameters
    ----------
    name : str
        Key in the ``params`` dict passed to ``simulate`` (unit in the name, e.g. ``gain_1_s``).
    lower, upper : float
        Search bounds, in ``unit``; finite, ``lower < upper`` (equal bounds are rejected: a
        fixed value is not a free parameter).
    initial : float
        Start value, strictly inside the bounds.
    unit : str
        SI unit of the value ("1" for dimensionless).
    description : str
        What the parameter is and where its bounds come from.
    log_scale : bool
        Search ``log(p)`` uniformly between ``log(lower)`` and ``log(upper)``, for parameters
        spanning decades; requires ``lower > 0``.

    Raises
    ------
    ParameterError
        Empty name, non-finite values, ``lower >= upper``, ``initial`` not strictly inside the
        bounds, or ``log_scale`` with ``lower <= 0``.
    """

    name: str
    lower: float
    upper: float
    initial: float
    unit: str = "1"
    description: str = ""
    log_scale: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ParameterError(f"ParameterSpec.name = {self.name!r}: must be a non-empty str")
        u = "" if self.unit in ("", "1") else f" {self.unit}"
        for fld in ("lower", "upper", "initial"):
            v = getattr(self, fld)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise ParameterError(f"ParameterSpec({self.name}).{fld} = {v!r}: not a number")
            if not math.isfinite(v):
                raise ParameterError(f"ParameterSpec({self.name}).{fld} = {v!r}{u}: not finite")
            object.__setattr__(self, fld, float(v))
        if not self.lower < self.upper:
            raise ParameterError(
                f"ParameterSpec({self.name}).upper = {self.upper!r}{u}: must be > lower = "
                f"{self.lower!r}{u}"
            )
        if not self.lower < self.initial < self.upper:
            raise ParameterError(
                f"ParameterSpec({self.name}).initial = {self.initial!r}{u}: must lie strictly "
                f"inside ({self.lower!r}, {self.upper!r}){u}"
            )
        if self.log_scale and self.lower <= 0.0:
            raise ParameterError(
                f"ParameterSpec({self.name}).lower = {self.lower!r}{u}: log_scale needs lower > 0"
            )

    def to_unit(self, value: float) -> float:
        """Normalised coordinate in [0, 1] of a parameter value."""
        if self.log_scale:
            return math.log(value / self.lower) / math.log(self.upper / self.lower)
        return (value - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: float) -> float:
        """Parameter value of a normalised coordinate (clipped to the bounds, exact at 0, 1)."""
        if u <= 0.0:
            return self.lower
        if u >= 1.0:
            return self.upper
        if self.log_scale:
            v = self.lower * math.exp(u * math.log(self.upper / self.lower))
        else:
            v = self.lower + u * (self.upper - self.lower)
        return min(max(v, self.lower), self.upper)


def rms_error(
    simulated_m: np.ndarray, measured_m: np.ndarray, weights: np.ndarray | None = None
) -> float:
    """(Weighted) RMS of ``measured - simulated`` [m]: ``sqrt(sum w e^2 / sum w)``; inf when a
    wild simulation overflows it."""
    e = np.asarray(measured_m, dtype=float) - np.asarray(simulated_m, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        if weights is None:
            r = float(np.sqrt(np.mean(e * e)))
        else:
            r = float(np.sqrt(np.sum(weights * e * e) / np.sum(weights)))
    return r if np.isfinite(r) else float("inf")


@dataclasses.dataclass(eq=False)
class CalibrationResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    params, initial_params : dict of str to float
        Fitted and start parameter values, in each spec's unit.
    rms_error_m, initial_rms_error_m : float
        Unweighted RMS position error [m] at the fitted and initial parameters (nan if the
        initial simulation failed).
    cost_m : float
        Value of the objective at the fitted parameters (weighted RMS error if weights were
        given) [m].
    residual_m : numpy.ndarray
        ``data.position_m - simulated_m`` at the fitted parameters [m].
    simulated_m, initial_simulated_m : numpy.ndarray
        Simulated position at the fitted and initial parameters [m] (nan if failed).
    nfev : int
        Objective evaluations (simulations) made by the optimiser, over all starts.
    n_failed : int
        Evaluations in which ``simulate`` raised or returned bad values.
    method, success, message : str, bool, str
        Optimiser and its termination.
    history : numpy.ndarray
        Best cost after each optimiser iteration [m].
    specs : tuple of ParameterSpec
    data : CalibrationData
    """

    params: dict[str, float]
    initial_params: dict[str, float]
    rms_error_m: float
    initial_rms_error_m: float
    cost_m: float
    residual_m: np.ndarray
    simulated_m: np.ndarray
    initial_simulated_m: np.ndarray
    nfev: int
    n_failed: int
    method: str
    success: bool
    message: str
    history: np.ndarray
    specs: tuple[ParameterSpec, ...]
    data: CalibrationData

    def at_bounds(self, rel_tol: float = 1e-3) -> dict[str, str]:
        """Fitted parameters within ``rel_tol`` of the search range from a bound, -> "lower"
        or "upper" (the range measured in the search's own scale: log for ``log_scale``).
        A parameter at a bound is not identified by the data, or its range is too narrow."""
        out: dict[str, str] = {}
        for s in self.specs:
            v = self.params[s.name]
            f = (math.log(v) if s.log_scale else v, math.log(s.lower) if s.log_scale else s.lower,
                 math.log(s.upper) if s.log_scale else s.upper)  # fmt: skip
            width = f[2] - f[1]
            if f[0] - f[1] <= rel_tol * width:
                out[s.name] = "lower"
            elif f[2] - f[0] <= rel_tol * width:
                out[s.name] = "upper"
        return out

    def to_dict(self, include_arrays: bool = False) -> dict[str, Any]:
        """JSON-ready summary (plain floats, NaN written as None).

        With ``include_arrays`` the time, measured, simulated and residual series are added as
        lists.
        """

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        out: dict[str, Any] = {
            "method": self.method,
            "success": bool(self.success),
            "message": self.message,
            "nfev": int(self.nfev),
            "n_failed": int(self.n_failed),
            "at_bounds": self.at_bounds(),
            "n_samples": self.data.n_samples,
            "rms_error_m": num(self.rms_error_m),
            "initial_rms_error_m": num(self.initial_rms_error_m),
            "cost_m": num(self.cost_m),
            "max_abs_residual_m": num(float(np.max(np.abs(self.residual_m)))),
            "params": {k: float(v) for k, v in self.params.items()},
            "initial_params": {k: float(v) for k, v in self.initial_params.items()},
            "parameters": [
                {
                    "name": s.name,
                    "unit": s.unit,
                    "lower": s.lower,
                    "upper": s.upper,
                    "initial": s.initial,
                    "fitted": float(self.params[s.name]),
                    "log_scale": s.log_scale,
                    "description": s.description,
                    "at_bound": bool(
                        np.isclose(self.params[s.name], s.lower, rtol=1e-9, atol=0.0)
                        or np.isclose(self.params[s.name], s.upper, rtol=1e-9, atol=0.0)
                    ),
                }
                for s in self.specs
            ],
        }
        if include_arrays:
            out["time_s"] = self.data.time_s.tolist()
            out["position_m"] = self.data.position_m.tolist()
            out["simulated_m"] = self.simulated_m.tolist()
            out["residual_m"] = self.residual_m.tolist()
        return out

    def to_json(self, path: str | Path, include_arrays: bool = False) -> Path:
        """Write :meth:`to_dict` as JSON; returns the path."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(include_arrays), indent=2, allow_nan=False))
        return path

    def plot(self, path: str | Path) -> Path:
        """Draw command, measured and simulated (initial, fitted) position, and the residual.

        Uses matplotlib's Agg canvas directly (no pyplot state, no display). Position in mm,
        time in s. Returns the path of the written image (format from its suffix).
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        d = self.data
        t = d.time_s
        fig = Figure(figsize=(9, 6.5), constrained_layout=True)
        FigureCanvasAgg(fig)
        ax0, ax1 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
        has_initial = bool(np.all(np.isfinite(self.initial_simulated_m)))
        ax0.plot(t, d.position_command_m * 1e3, "k--", lw=1, label="command")
        ax0.plot(t, d.position_m * 1e3, color="C0", lw=2.5, alpha=0.5, label="measured")
        if has_initial:
            rms0_mm = self.initial_rms_error_m * 1e3
            ax0.plot(
                t, self.initial_simulated_m * 1e3, color="C1", lw=1,
                label=f"simulated, initial (RMS {rms0_mm:.3g} mm)",
            )  # fmt: skip
        ax0.plot(
            t, self.simulated_m * 1e3, color="C2", lw=1,
            label=f"simulated, fitted (RMS {self.rms_error_m * 1e3:.3g} mm)",
        )  # fmt: skip
        ax0.set_ylabel("position [mm]")
        fitted = ", ".join(f"{s.name} = {self.params[s.name]:.5g} {s.unit}" for s in self.specs)
        ax0.set_title(f"calibration ({self.method}): {fitted}", fontsize=9)
        ax0.legend(loc="best", fontsize=8)
        if has_initial:
            residual0_mm = (d.position_m - self.initial_simulated_m) * 1e3
            ax1.plot(t, residual0_mm, color="C1", lw=0.8, alpha=0.7, label="initial")
        ax1.plot(t, self.residual_m * 1e3, color="C2", lw=0.8, label="fitted")
        ax1.axhline(0.0, color="k", lw=0.5)
        ax1.set_ylabel("measured - simulated [mm]")
        ax1.set_xlabel("time [s]")
        ax1.legend(loc="best", fontsize=8)
        for a in (ax0, ax1):
            a.grid(True, alpha=0.3)
        path = Path(path)
        fig.savefig(path, dpi=110)
        return path


def _check_specs(specs: Sequence[ParameterSpec]) -> tuple[ParameterSpec, ...]:
    specs = tuple(specs)
    if not specs:
        raise ParameterError("specs is empty: need at least one ParameterSpec")
    seen: set[str] = set()
    for s in specs:
        if not isinstance(s, ParameterSpec):
            raise ParameterError(f"specs contains {s!r}: expected ParameterSpec")
        if s.name in seen:
            raise ParameterError(f"specs: parameter name {s.name!r} appears twice")
        seen.add(s.name)
    return specs


def _check_weights(weights: Any, n: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = np.asarray(weights, dtype=float)
    if w.shape != (n,):
        raise ParameterError(f"weights has shape {w.shape}: expected ({n},), one per sample")
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ParameterError("weights must be finite and >= 0")
    if not np.sum(w) > 0.0:
        raise ParameterError("weights sum to 0: at least one sample must count")
    return w


def fit(
    simulate: Simulate,
    data: CalibrationData,
    specs: Sequence[ParameterSpec],
    *,
    method: str = "complex-rf",
    rng: np.random.Generator | None = None,
    max_evals: int = 2000,
    weights: Any = None,
    failure_cost_m: float | None = None,
    n_starts: int = 1,
    **options: Any,
) -> CalibrationResult:
    """Fit model parameters to recorded position data by minimising the RMS position error.

    Parameters
    ----------
    simulate : callable
        ``simulate(params, data) -> position_m``: ``params`` maps each spec name to a value (in
        its unit), the return is the simulated position [m] at ``data.time_s``, shape ``(N,)``.
        It must be deterministic for a given ``params``.
    data : CalibrationData
        The recording to fit.
    specs : sequence of ParameterSpec
        Free parameters (unique names).
    method : str
        ``"complex-rf"`` (default), ``"differential-evolution"`` or a scipy method of
        :data:`twin.analysis.optimize.SCIPY_METHODS`; see :func:`twin.analysis.optimize.minimize`.
    rng : numpy.random.Generator, optional
        Seeded generator, required by the stochastic methods.
    max_evals : int
        Budget of simulations for the optimiser.
    weights : array_like, shape (N,), optional
        Non-negative per-sample weights of the squared error (e.g. 0 to mask a transient).
    failure_cost_m : float, optional
        Cost [m] given to parameters where ``simulate`` fails; default 10 x the largest
        peak-to-peak range of the measured and commanded position (at least 1e-9 m).
    n_starts : int
        Independent optimiser runs, the best kept (multi-start). The first starts from the
        specs' initial values; for Complex-RF every run draws a new random complex (still
        containing the initial values), for the other methods runs after the first start from
        points drawn uniformly in the normalised box with ``rng``. ``max_evals`` applies to
        each run. Useful against local minima and flat regions of the cost, e.g. a rate or
        force limit whose upper bound is above anything the recording reaches: there the cost
        does not depend on the limit and a search can settle on a model without it.
    **options
        Passed to the optimiser (e.g. ``n_points``, ``gamma``, ``tol_x`` for Complex-RF,
        ``xatol`` for Nelder-Mead). The optimiser works on the normalised coordinates in
        ``[0, 1]``.

    Notes
    -----
    On the rate-limited servo of ``tests/unit/test_calibration_core.py`` (2 parameters, rate
    limit searched up to 10x its true value), Complex-RF with Box's default of ``2 n = 4``
    points settled in 5 of 40 seeds on the flat region where the rate limit never acts (RMS
    error 130x the noise); with ``n_points=6`` (3 n) or ``n_starts=2`` in none of 40, each at
    about twice the evaluations. For models with saturation limits, use one of them.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ParameterError
        Bad specs, weights, method or options.
    TwinError
        ``simulate`` failed at every evaluated point (the first failure is chained), or failed
        when re-run at the fitted parameters.
    """
    if not isinstance(data, CalibrationData):
        raise ParameterError(f"data = {type(data).__name__}: expected CalibrationData")
    if not callable(simulate):
        raise ParameterError(f"simulate = {simulate!r}: not callable")
    specs = _check_specs(specs)
    n = data.n_samples
    w = _check_weights(weights, n)
    if failure_cost_m is None:
        scale = max(float(np.ptp(data.position_m)), float(np.ptp(data.position_command_m)))
        failure_cost_m = 10.0 * max(scale, 1e-10)
    elif not (math.isfinite(failure_cost_m) and failure_cost_m > 0.0):
        raise ParameterError(f"failure_cost_m = {failure_cost_m!r} m: must be finite and > 0")
    m = method.lower().replace("_", "-") if isinstance(method, str) else method
    if m not in ("complex-rf", "differential-evolution", *SCIPY_METHODS):
        known = ", ".join(("complex-rf", "differential-evolution", *SCIPY_METHODS))
        raise ParameterError(f"method = {method!r}: unknown; expected one of {known}")

    def params_of(u: np.ndarray) -> dict[str, float]:
        return {s.name: s.from_unit(float(ui)) for s, ui in zip(specs, u, strict=True)}

    def run(params: dict[str, float]) -> np.ndarray:
        """Simulated position, or raise _BadPoint."""
        y = np.asarray(simulate(dict(params), data), dtype=float)
        if y.shape != (n,):
            raise _BadPoint(f"simulate returned shape {y.shape}, expected ({n},)")
        if not np.all(np.isfinite(y)):
            raise _BadPoint("simulate returned non-finite values")
        return y

    failures = {"n": 0, "first": None}

    def cost(u: np.ndarray) -> float:
        try:
            y = run(params_of(u))
        except Exception as exc:  # a failing model is a bad point, not a crash
            failures["n"] += 1
            if failures["first"] is None:
                failures["first"] = exc
            return failure_cost_m
        return rms_error(y, data.position_m, w)

    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ParameterError(f"n_starts = {n_starts!r}: must be an integer >= 1")
    if n_starts > 1 and not isinstance(rng, np.random.Generator):
        raise ParameterError(f"rng = {rng!r}: n_starts > 1 needs a seeded numpy.random.Generator")

    u0 = np.array([s.to_unit(s.initial) for s in specs])
    bounds = np.column_stack([np.zeros(len(specs)), np.ones(len(specs))])
    res = None
    nfev = 0
    for i in range(n_starts):
        start = u0 if i == 0 or m == "complex-rf" else rng.random(len(specs))  # type: ignore[union-attr]
        r = minimize(cost, start, bounds, method=m, rng=rng, max_evals=max_evals, **options)
        nfev += int(r.nfev)
        if res is None or r.fun < res.fun:
            res = r
    if failures["n"] >= nfev:
        raise TwinError(
            f"simulate failed at all {nfev} evaluated points; first failure: {failures['first']!r}"
        ) from failures["first"]

    fitted = params_of(np.asarray(res.x))
    try:
        y_fit = run(fitted)
    except Exception as exc:
        raise TwinError(
            f"simulate failed when re-run at the fitted parameters {fitted}: {exc!r}"
        ) from exc
    initial = {s.name: s.initial for s in specs}
    try:
        y0 = run(initial)
        rms0 = rms_error(y0, data.position_m)
    except Exception:
        y0 = np.full(n, np.nan)
        rms0 = float("nan")
    return CalibrationResult(
        params=fitted,
        initial_params=initial,
        rms_error_m=rms_error(y_fit, data.position_m),
        initial_rms_error_m=rms0,
        cost_m=rms_error(y_fit, data.position_m, w),
        residual_m=data.position_m - y_fit,
        simulated_m=y_fit,
        initial_simulated_m=y0,
        nfev=nfev,
        n_failed=int(failures["n"]),
        method=str(res.method),
        success=bool(res.success),
        message=str(res.message),
        history=np.asarray(res.history, dtype=float),
        specs=specs,
        data=data,
    )


class _BadPoint(TwinError):
    """``simulate`` returned an unusable array at one parameter point."""
