"""A DUT from an FMU (issue 20): the twin exports its own EMA as an FMU and takes it back as
``[dut] fmu``; the round trip reproduces the built-in EMA's DUT step ([AL] Fig. 12b).

What differs, and the bound it gives: the FMU's rod follows the FMU's position through the DUT
lock constraint and the constraint's force reaches the FMU one control tick later (one tick of
coupling delay, and the constraint's own lag of about one tick), and the FMU's controller sees
its own position while the built-in EMA's sees the rig's DUT position sensor (a 500 Hz first
order, time constant 0.32 ms). Each shifts the response by at most its lag, so the rod's
position differs by at most the peak DUT speed times 2 ticks + 0.32 ms, and the step's rise and
63 % times by at most that lag.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

import twin
from twin.config import load_scenario
from twin.core.errors import ScenarioError
from twin.cosim import create_experiment
from twin.cosim.fmu_export import export_fmu


@pytest.fixture(scope="module")
def ema_fmu(tmp_path_factory):
    return export_fmu("ema-dut-step", tmp_path_factory.mktemp("ema") / "ema.fmu", model="ema")


def test_the_round_trip_reproduces_the_built_in_dut_step(ema_fmu, tmp_path):
    built = twin.run("ema-dut-step", out_dir=tmp_path / "built")
    fmu = twin.run("ema-dut-step", {"dut.fmu": str(ema_fmu)}, tmp_path / "fmu")
    assert built.summary["status"] == fmu.summary["status"] == "completed"
    assert fmu.summary["dut_fmu"]["control_ticks"] == 1500
    a, b = built.results, fmu.results
    sc = load_scenario("ema-dut-step")
    lag = 2 * sc.run.control_dt_s + 1.0 / (2 * math.pi * sc.sensors.dut_position.bandwidth_hz)
    x_a, x_b = np.asarray(a["ema.dut_x"]), np.asarray(b["ema.dut_x"])
    v_peak = built.summary["metrics"]["dut_peak_speed_m_s"]
    assert np.max(np.abs(x_a - x_b)) <= v_peak * lag  # 0.10 mm of a 10 mm step
    ma, mb = built.summary["metrics"], fmu.summary["metrics"]
    for k in ("dut_rise_time_s", "dut_t63_s"):
        assert abs(ma[k] - mb[k]) <= lag, k
    assert abs(mb["dut_final_error_m"]) < 1e-5  # the FMU's EMA reaches the command
    # and it is the FMU that moves the rod: its motor current is not logged by the station
    assert np.all(np.asarray(b["ema.dut_current"]) == 0.0)
    assert np.max(np.asarray(a["ema.dut_current"])) > 1.0


SERVO = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Servo(Fmi2Slave):
    """A force source: a stiff PD position servo on the rod, F = K (x_cmd - x) - C v."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x_cmd = self.x = self.v = self.force = 0.0
        for name in ("x_cmd", "x", "v"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.register_variable(Real("force", causality=Fmi2Causality.output))

    def do_step(self, t, dt):
        self.force = 2.0e6 * (self.x_cmd - self.x) - 2.0e4 * self.v
        return True
'''


def test_a_force_driven_fmu_holds_the_rod_where_its_force_meets_the_load(tmp_path):
    """A force-source FMU (a PD servo, K = 2e6 N/m, built here with pythonfmu) mapped with the
    rod's position and velocity: as the rod settles after the step, the servo's force
    K (x_cmd - x) - C v from the logged position and velocity equals the load the rig's load
    cell puts on the DUT (the net force on a rod nearly at rest is zero), within 1 % of that
    load (what is left is the inertia of the rod and the surface, still creeping)."""
    import subprocess
    import sys

    (tmp_path / "servo.py").write_text(SERVO)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", "servo.py", "-d", "."],
                   cwd=tmp_path, check=True, capture_output=True)  # fmt: skip
    over = {"dut.fmu": str(tmp_path / "Servo.fmu"), "dut.fmu_drives": "force",
            "dut.fmu_output": "force", "dut.fmu_command": "x_cmd", "dut.fmu_rod_position": "x",
            "dut.fmu_rod_velocity": "v", "run.duration_s": 0.25}  # fmt: skip
    out = twin.run("ema-dut-step", over, tmp_path / "run")
    assert out.summary["status"] == "completed", out.summary["message"]
    r = out.results
    x, load = np.asarray(r["ema.dut_x"])[-10:], np.asarray(r["ema.dut_load"])[-10:]
    servo = 2.0e6 * (0.010 - x) - 2.0e4 * np.asarray(r["ema.dut_v"])[-10:]
    assert np.all(x > 0.008)  # it moved the rod most of the 10 mm against a 1e5 N/m load
    assert np.max(np.abs(servo - load)) <= 0.01 * np.max(np.abs(load))


def test_mapping_errors_are_refused_on_one_line(ema_fmu, tmp_path):
    over = {"dut.fmu": str(ema_fmu), "dut.fmu_drives": "force",
            "dut.fmu_output": "motor_current_a", "dut.fmu_load_force": "load_force_n"}  # fmt: skip
    with pytest.raises(ScenarioError, match=r"used with dut\.fmu_drives = 'position'"):
        load_scenario("ema-dut-step", over)
    for key, value, what in (
        ("dut.fmu_output", "nope", "not a real output of the FMU; its real outputs: "),
        ("dut.fmu_command", "rod_position_m", "not a real input"),
    ):
        with pytest.raises(ScenarioError, match=what) as e:
            create_experiment(load_scenario("ema-dut-step", {"dut.fmu": str(ema_fmu), key: value}))
        assert "\n" not in str(e.value)
    with pytest.raises(ScenarioError, match="no such file"):
        create_experiment(load_scenario("ema-dut-step", {"dut.fmu": str(tmp_path / "no.fmu")}))


def test_without_the_cosim_layer_the_fmu_is_not_silently_dropped(ema_fmu, tmp_path):
    from twin.experiments import create_experiment as plain

    exp = plain(load_scenario("ema-dut-step", {"dut.fmu": str(ema_fmu)}))
    with pytest.raises(ScenarioError, match="co-simulation layer"):
        exp.run(tmp_path / "run")
    assert not (tmp_path / "run").exists()  # refused before the run directory is made
