"""Bad input: every user error is one clear line naming the field, the value and the unit,
with no traceback (issue 2), from the command line and from Python."""

import subprocess
import sys

import pytest

from twin.config import load_scenario
from twin.core.errors import ScenarioError

BASE = """
name = "bad"
station = "ema_station"
kind = "locked_step"
[run]
duration_s = 0.01
"""

CASES = {
    "unknown key": (
        "[hydraulics.cylinder]\ndead_volme_a_m3 = 1e-5\n",
        ["unknown key", "hydraulics.cylinder.dead_volme_a_m3", "dead_volume_a_m3"],
    ),
    "negative volume": (
        "[hydraulics.cylinder]\ndead_volume_a_m3 = -1e-5\n",
        ["hydraulics.cylinder.dead_volume_a_m3", "-1e-05", "m^3", "must be > 0"],
    ),
    "gain of the wrong sign": (
        "[controller]\nproportional_gain_1_n = -1.4e-5\n",
        ["controller.proportional_gain_1_n", "-1.4e-05", "1/N", "must be > 0"],
    ),
    "non-numeric value": (
        '[hydraulics.oil]\nbulk_modulus_pa = "stiff"\n',
        ["hydraulics.oil.bulk_modulus_pa", "'stiff'", "Pa", "must be a number"],
    ),
    "control step not a multiple of the physics step": (
        "[run]\ncontrol_dt_s = 1.5e-4\n",
        ["run.control_dt_s", "0.00015", "s", "whole multiple"],
    ),
    "relief below supply": (
        "[hydraulics.cylinder]\nrelief_pressure_pa = 2e7\n",
        ["relief_pressure_pa", "2e7".replace("2e7", "20000000.0"), "Pa", "supply_pressure_pa"],
    ),
    "not TOML": ("[run\n", ["not valid TOML"]),
}


def _write(tmp_path, extra):
    text = BASE + extra
    if extra.startswith("[run]"):
        text = BASE.replace("[run]\nduration_s = 0.01\n", "") + extra
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", list(CASES))
def test_cli_one_line_error(tmp_path, case):
    extra, needles = CASES[case]
    path = _write(tmp_path, extra)
    proc = subprocess.run(
        [sys.executable, "-m", "twin", "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ")
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.mark.parametrize("case", list(CASES))
def test_python_api_raises_scenario_error(tmp_path, case):
    extra, needles = CASES[case]
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, extra))
    assert needles[0] in str(info.value)


def test_override_errors_name_the_key():
    with pytest.raises(ScenarioError, match=r"run\.duration_s = -1\.0 s: must be > 0"):
        load_scenario("ema-locked-step", ["run.duration_s=-1"])
    with pytest.raises(ScenarioError, match=r"unknown key run\.durattion_s"):
        load_scenario("ema-locked-step", {"run.durattion_s": 1.0})
    with pytest.raises(ScenarioError, match="must look like key=value"):
        load_scenario("ema-locked-step", ["run.duration_s"])


def test_unknown_scenario_lists_known():
    with pytest.raises(ScenarioError, match="ema-locked-step"):
        load_scenario("no-such-scenario")


def test_calibrate_cli_bad_source_is_one_line(tmp_path):
    bad = tmp_path / "data.txt"
    bad.write_text("x")
    proc = subprocess.run(
        [sys.executable, "-m", "twin", "calibrate", str(bad), "--model", "ema"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "must be a results directory or a .csv file" in proc.stderr


def test_calibrate_cli_on_csv(tmp_path):
    """A CSV record (columns time_s, position_command_m, position_m, force_n) is calibrated and
    the fitted values, RMS error and the files are reported."""
    import numpy as np

    from twin.analysis.calibration import CalibrationData
    from twin.analysis.dut_calibration import model_params
    from twin.controllers.feedforward import simulate_dut_model

    t = np.arange(0, 0.6, 1e-3)
    cmd = np.where(t < 0.1, 0.0, np.where(t < 0.3, 0.004, np.where(t < 0.45, -0.008, 0.01)))
    load = 1e6 * cmd
    x, _ = simulate_dut_model("ema", model_params("ema", {}), t, cmd, load)
    path = tmp_path / "rec.csv"
    CalibrationData.from_arrays(time_s=t, position_command_m=cmd, position_m=x,
                                force_n=load).to_csv(path)  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-m", "twin", "calibrate", str(path), "--model", "ema", "--max-evals",
         "400", "--start", "torque_constant_n_m_a=0.6", "--out", str(tmp_path / "cal")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "torque_constant_n_m_a" in proc.stdout and "RMS position error" in proc.stdout
    assert (tmp_path / "cal" / "calibration.json").exists()
    assert (tmp_path / "cal" / "calibration.png").exists()
    # the fitted keys as a scenario fragment a scenario can take: its keys load as overrides
    import tomllib

    from twin.config import load_scenario

    frag = tomllib.loads((tmp_path / "cal" / "calibrated.toml").read_text())
    fitted = frag["feedforward"]["ema_model"]
    assert set(fitted) == {"rotor_inertia_kg_m2", "viscous_friction_n_m_s", "torque_constant_n_m_a"}
    assert (tmp_path / "cal" / "calibrated.toml").read_text().startswith("# calibrated: ")
    sc = load_scenario("ema-dut-step-ff", {"feedforward.ema_model": fitted})
    assert sc.stations[0].ema_model.torque_constant_n_m_a == fitted["torque_constant_n_m_a"]


def test_analyze_linear_cli_prints_table_and_writes_bode(tmp_path):
    from twin.cli import main

    png = tmp_path / "bode.png"
    assert main(["analyze", "linear", "ema_station", "--out", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_analyze_sweep_cli(tmp_path, capsys):
    from twin.cli import main

    png = tmp_path / "sweep.png"
    assert main(["analyze", "sweep", "ema-locked-step", "--frequencies", "20", "100",
                 "--out", str(png)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "d|G| [dB]" in out and png.exists()
