"""The pytest plugin of twin.testing on a folder of two user-style scenarios (issue 21).

The two files are written only from the README: the worked example (an EMA station with 0.5 L
of extra volume per chamber, ``extends`` a shipped scenario) and a fault (the E-stop of the README's
``[[events]]`` table). The plugin runs in a pytest of its own (a subprocess,
``-p twin.testing.plugin``: the installed entry point is not needed), as a user's suite would.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

HALF_LITRE = """\
extends = "ema-locked-step"
name = "ema-half-litre"
description = "EMA side, locked DUT, 0.5 L extra volume per chamber, the shipped force steps"

[hydraulics.cylinder]
extra_volume_a_m3 = 0.5e-3
extra_volume_b_m3 = 0.5e-3
"""

ESTOP = """\
extends = "ema-locked-step"
name = "ema-estop"
description = "EMA side, the operator's E-stop at 20 ms into the force steps"

[[events]]
time_s = 0.02
kind = "estop"
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("user") / "my-scenarios"
    d.mkdir()
    (d / "ema-half-litre.toml").write_text(HALF_LITRE)
    (d / "ema-estop.toml").write_text(ESTOP)
    return d


def _pytest(folder: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "twin.testing.plugin", "-p", "no:cacheprovider",
         "-W", "error", "-q", "-rA", "--twin-scenarios", str(folder), "--twin-duration",
         "0.05", *args],
        cwd=folder.parent, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip


def test_the_readme_example_passes_and_the_fault_is_reported(folder):
    r = _pytest(folder)
    out = r.stdout
    for check in ("mass_balance", "power_balance", "force_path", "no_trip"):
        assert f"PASSED my-scenarios/ema-half-litre.toml::{check}" in out, out
    for check in ("mass_balance", "power_balance"):
        assert f"PASSED my-scenarios/ema-estop.toml::{check}" in out, out
    # the E-stop trips the supervisor: the message names station, cause, value and limit
    assert "FAILED my-scenarios/ema-estop.toml::no_trip" in out, out
    assert re.search(r"ema-estop.toml: station 'ema': tripped at t = 0.02 s by estop: value 1, "
                     r"limit 0", out), out  # fmt: skip
    # cut at 0.05 s the run's peak force is the first 5 kN step, at whose onset the load pin
    # opens by 1.3 % of the load cell's deflection: beyond the 1 % share (twin/engine/
    # consistency.py), and the test says so with station, quantity, value and bound
    assert "FAILED my-scenarios/ema-estop.toml::force_path" in out, out
    assert re.search(r"ema-estop.toml: station 'ema' force path: load_pin_violation_m = "
                     r"[0-9.e-]+ beyond its bound <= [0-9.e-]+", out), out  # fmt: skip
    assert "2 failed, 6 passed" in out, out
    assert r.returncode == 1


def test_markers_select_the_checks(folder):
    r = _pytest(folder, "-m", "twin and not twin_no_trip and not twin_force_path")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "4 passed, 4 deselected" in r.stdout, r.stdout
    r = _pytest(folder, "-m", "twin_mass_balance")
    assert r.returncode == 0 and "2 passed, 6 deselected" in r.stdout, r.stdout


def test_a_folder_without_scenarios_is_a_usage_error(tmp_path):
    r = _pytest(tmp_path)
    assert r.returncode == 4  # pytest's usage error
    assert "holds no *.toml scenario file" in r.stderr
