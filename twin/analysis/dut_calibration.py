"""Calibration of the feed-forward's DUT models ([AL] 6.1): fit the EMA's J_m, B, K_t or the
SHA's loop gain, natural frequency, damping and valve limits to recorded position data.

The model is :func:`twin.controllers.feedforward.simulate_dut_model` run offline (its own
position feedback) on the recorded command and load; the fit minimises the RMS position error
over a series of steps of both signs and several amplitudes (:mod:`twin.analysis.calibration`,
Complex-RF by default as in [AL], scipy optimisers beside it).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from twin.analysis.calibration import CalibrationData, CalibrationResult, ParameterSpec, fit
from twin.controllers.feedforward import EMAModelParams, SHAModelParams, simulate_dut_model
from twin.core.errors import TwinError
from twin.core.params import replace_checked

__all__ = [
    "CALIBRATION_SCENARIOS",
    "DEFAULT_SPECS",
    "MODEL_SECTIONS",
    "calibrate_dut",
    "calibrate_from_scenario",
    "calibration_toml",
    "data_from_results",
    "model_params",
]

#: The scenario section of each model's parameters.
MODEL_SECTIONS = {"ema": "feedforward.ema_model", "sha": "feedforward.sha_model"}

#: Free parameters per model, bounds wide enough for any EMA/SHA of the 40 kN class; the start
#: values are the models' uncalibrated defaults (data-sheet guesses, EMAModelParams /
#: SHAModelParams), not the twin's plant.
DEFAULT_SPECS: dict[str, tuple[ParameterSpec, ...]] = {
    "ema": (
        ParameterSpec("rotor_inertia_kg_m2", 2e-4, 2e-2, 1.5e-3, "kg m^2",
                      "motor + screw inertia J_m", log_scale=True),
        ParameterSpec("viscous_friction_n_m_s", 1e-5, 5e-2, 1e-3, "N m s/rad",
                      "viscous friction B", log_scale=True),
        ParameterSpec("torque_constant_n_m_a", 0.2, 5.0, 0.98, "N m/A",
                      "torque constant K_t", log_scale=True),
    ),
    "sha": (
        ParameterSpec("position_gain_1_m", 20.0, 2000.0, 150.0, "1/m",
                      "position loop gain K_p", log_scale=True),
        ParameterSpec("natural_frequency_rad_s", 20.0, 3000.0, 150.0, "rad/s",
                      "second-order resonance w", log_scale=True),
        ParameterSpec("damping_ratio", 0.1, 3.0, 0.7, "1", "second-order damping delta"),
        ParameterSpec("valve_max", 0.2, 2.0, 1.0, "1", "max valve position"),
        ParameterSpec("valve_min", -2.0, -0.2, -1.0, "1", "min valve position"),
    ),
}  # fmt: skip


def model_params(model: str, values: dict[str, float], base: Any = None) -> Any:
    """The model's parameter set with ``values`` replaced (validated)."""
    if model == "ema":
        return replace_checked(base or EMAModelParams(), **values)
    if model == "sha":
        return replace_checked(base or SHAModelParams(), **values)
    raise TwinError(f"model = {model!r}: must be 'ema' or 'sha'")


def data_from_results(run_dir: str | Path, station: str | None = None) -> CalibrationData:
    """Calibration data from a twin results directory: time, DUT command, DUT position and the
    load on the DUT (``dut_load``, opposing extension)."""
    from twin.io.results import load_results

    res = load_results(run_dir)
    st = station or res.attrs.get("stations", "ema").split(",")[0]
    return CalibrationData.from_arrays(
        time_s=res.time,
        position_command_m=res[f"{st}.dut_cmd"],
        position_m=res[f"{st}.dut_x_meas"],
        force_n=res[f"{st}.dut_load"],
    )


def calibrate_dut(
    model: str,
    data: CalibrationData,
    *,
    start: dict[str, float] | None = None,
    specs: tuple[ParameterSpec, ...] | None = None,
    base: Any = None,
    method: str = "complex-rf",
    rng: np.random.Generator | None = None,
    max_evals: int = 600,
    command_delay_s: float = 0.0,
    substeps: int = 1,
    **options: Any,
) -> CalibrationResult:
    """Fit a DUT model to ``data``.

    Parameters
    ----------
    model : {"ema", "sha"}
    data : CalibrationData
        Uniformly sampled record (command, position, load on the DUT).
    start : dict, optional
        Start values replacing the specs' initial values.
    specs : tuple of ParameterSpec, optional
        Free parameters (default :data:`DEFAULT_SPECS`).
    base : EMAModelParams or SHAModelParams, optional
        Values of the parameters that are not fitted.
    method, rng, max_evals, options
        See :func:`twin.analysis.calibration.fit`.
    command_delay_s, substeps
        See :func:`twin.controllers.feedforward.simulate_dut_model`.
    """
    specs = specs or DEFAULT_SPECS[model]
    if start:
        names = {s.name for s in specs}
        for key in start:
            if key not in names:
                raise TwinError(f"start: unknown parameter {key!r}; free: {sorted(names)}")
        specs = tuple(
            dataclasses.replace(s, initial=float(start[s.name])) if s.name in start else s
            for s in specs
        )

    def simulate(params: dict[str, float], d: CalibrationData) -> np.ndarray:
        p = model_params(model, params, base)
        x, _ = simulate_dut_model(model, p, d.time_s, d.position_command_m, d.force_n,
                                  command_delay_s=command_delay_s, substeps=substeps)  # fmt: skip
        return x

    return fit(simulate, data, specs, method=method, rng=rng or np.random.default_rng(0),
               max_evals=max_evals, **options)  # fmt: skip


def calibration_toml(res: CalibrationResult, model: str, source: str) -> str:
    """A scenario fragment of the fitted parameters: ``[feedforward.<model>_model]`` with a
    header saying where they come from (``source``: the record and the command that fitted it).

    Copy it into a scenario (or a ``[stations.<name>.feedforward.<model>_model]`` section), or
    start a scenario from it with ``extends`` and name the kind and station there.
    """
    if model not in MODEL_SECTIONS:
        raise TwinError(f"model = {model!r}: must be 'ema' or 'sha'")
    resid = float(np.max(np.abs(res.residual_m))) if res.residual_m.size else float("nan")
    lines = [
        f"# calibrated: {source}",
        f"# {res.method}, {res.nfev} simulations; RMS position error {res.rms_error_m:.3g} m "
        f"(initial {res.initial_rms_error_m:.3g} m), peak residual {resid:.3g} m",
        f"[{MODEL_SECTIONS[model]}]",
    ]
    lines += [f"{k} = {v:.6g}" for k, v in res.params.items()]
    return "\n".join(lines) + "\n"


#: The shipped calibration records: model -> scenario ([AL] 6.1: steps of both signs and
#: several amplitudes under load).
CALIBRATION_SCENARIOS = {"ema": "ema-calibration-steps", "sha": "sha-calibration-steps"}


def calibrate_from_scenario(
    model: str,
    out_dir: str | Path,
    *,
    overrides: dict[str, Any] | None = None,
    method: str = "differential-evolution",
    seed: int = 0,
    max_evals: int = 8000,
) -> tuple[CalibrationResult, str]:
    """Run the model's calibration record (:data:`CALIBRATION_SCENARIOS`) into ``out_dir`` and
    fit the model to it, as ``twin run`` + ``twin calibrate`` do; returns the result and its
    scenario fragment (:func:`calibration_toml`).

    The default method is the global differential evolution: on the EMA record a single
    Complex-RF run ([AL]'s method, ``twin calibrate``'s default) from the uncalibrated start
    stalls on a worse point in 4 of 6 seeds (RMS 2e-5 to 1.5e-4 m against the 4.8e-6 m noise
    on synthetic data of known parameters; measured), differential evolution finds the same
    minimum from every seed tried (4 of 4; on the SHA record both agree).
    """
    from twin.api import run as run_scenario

    name = CALIBRATION_SCENARIOS[model]
    run = run_scenario(name, overrides or {}, out_dir)
    if run.summary["status"] != "completed":
        raise TwinError(f"calibration record {name}: {run.summary['status']}: "
                        f"{run.summary.get('message', '')}")  # fmt: skip
    res = calibrate_dut(model, data_from_results(run.out_dir), method=method,
                        rng=np.random.default_rng(seed), max_evals=max_evals)  # fmt: skip
    how = (f"twin calibrate --model {model} --method {method} --seed {seed} on the run of "
           f"{name}")  # fmt: skip
    return res, calibration_toml(res, model, how)
