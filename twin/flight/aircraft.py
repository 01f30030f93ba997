"""JSBSim flight model of the Iron Bird's aircraft (the ``f16``), flown on the rig's measured
surface positions.

JSBSim's flight-control system writes the surface positions (``fcs/*-pos-rad``) on every run,
so a stock aircraft always flies on its own commands. :func:`patched_aircraft_root` derives, at
run time and from the installed package (no copy of JSBSim's files is committed), an aircraft
``f16_twin`` whose aerodynamics read ``twin/<surface>-pos-rad`` instead. Those are switches
that pass the FCS output through while ``twin/use-rig`` is 0 (for the trim) and the rig's
measured positions ``twin/<surface>-meas-rad`` once it is 1; the FCS outputs then become the
actuator position commands.

Units are converted here only: JSBSim's feet, slugs and psf become SI at this edge
(1 ft = 0.3048 m, 1 psf = 47.880259 Pa).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import jsbsim

from twin.core.errors import TwinError

__all__ = ["SURFACES", "FlightState", "JSBSimAircraft", "patched_aircraft_root"]

FT_M = 0.3048
PSF_PA = 47.880259
#: JSBSim surface properties the rig replaces (the aerodynamics' inputs)
SURFACES = ("elevator", "aileron", "rudder")


def patched_aircraft_root(base: str = "f16") -> Path:
    """A JSBSim root (aircraft/, engine/, systems/) holding ``<base>_twin``, derived from the
    installed ``<base>``; created once per process in a temporary folder, removed when the
    process exits."""
    src_root = Path(jsbsim.get_default_root_dir())
    src = src_root / "aircraft" / base
    if not (src / f"{base}.xml").exists():
        raise TwinError(f"JSBSim aircraft {base!r} not found under {src_root}")
    root = Path(tempfile.mkdtemp(prefix="twin-jsbsim-"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    (root / "aircraft").mkdir()
    for sub in ("engine", "systems"):
        if (src_root / sub).exists():
            os.symlink(src_root / sub, root / sub)
    dst = root / "aircraft" / f"{base}_twin"
    shutil.copytree(src, dst)
    (dst / f"{base}.xml").unlink()
    xml = (src / f"{base}.xml").read_text()
    head, aero = xml.split("<aerodynamics>", 1)
    for s in SURFACES:
        aero = aero.replace(f"fcs/{s}-pos-rad", f"twin/{s}-pos-rad")
    decl = (
        "".join(f'  <property value="0">twin/{s}-meas-rad</property>\n' for s in SURFACES)
        + '  <property value="0">twin/use-rig</property>\n'
    )
    chan = (
        '  <channel name="Twin rig">\n'
        + "".join(
            f'   <switch name="twin/{s}-pos-rad">\n'
            f'    <default value="fcs/{s}-pos-rad"/>\n'
            f'    <test value="twin/{s}-meas-rad"> twin/use-rig EQ 1 </test>\n'
            "   </switch>\n"
            for s in SURFACES
        )
        + "  </channel>\n"
    )
    head = re.sub(r"(<flight_control[^>]*>\n)", lambda m: m.group(1) + decl, head, count=1)
    head = head.replace("</flight_control>", chan + " </flight_control>", 1)
    head = re.sub(r'<fdm_config name="[^"]*"', f'<fdm_config name="{base}_twin"', head, count=1)
    (dst / f"{base}_twin.xml").write_text(head + "<aerodynamics>" + aero)
    return root


@contextlib.contextmanager
def quiet_stdout():
    import sys

    sys.stdout.flush()
    fd = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(fd, 1)
            os.close(fd)


@dataclass(frozen=True)
class FlightState:
    """What the rig needs from the aircraft each frame (SI)."""

    time_s: float
    qbar_pa: float
    alpha_rad: float
    beta_rad: float
    mach: float
    altitude_m: float
    phi_rad: float
    theta_rad: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    commands_rad: dict[str, float]  # FCS surface commands (elevator, aileron, rudder)


class JSBSimAircraft:
    """The patched aircraft, trimmed, stepped at its own rate with the rig in the loop.

    Parameters
    ----------
    altitude_m, mach : float
        Trim condition ([AL] 6.4: 5000 m, Mach 0.7).
    rate_hz : float
        JSBSim's rate; the rig exchanges data with it once per frame.
    """

    _root: Path | None = None

    def __init__(self, altitude_m: float = 5000.0, mach: float = 0.7, rate_hz: float = 125.0,
                 base: str = "f16") -> None:  # fmt: skip
        if JSBSimAircraft._root is None:
            JSBSimAircraft._root = patched_aircraft_root(base)
        with quiet_stdout():  # JSBSim prints a banner on the C-level stdout
            self.fdm = fdm = jsbsim.FGFDMExec(str(JSBSimAircraft._root))
        fdm.set_debug_level(0)
        if not fdm.load_model(f"{base}_twin"):
            raise TwinError(f"JSBSim could not load the patched aircraft {base}_twin")
        fdm.set_dt(1.0 / rate_hz)
        fdm["ic/h-sl-ft"] = altitude_m / FT_M
        fdm["ic/mach"] = mach
        fdm["ic/psi-true-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        try:
            fdm["simulation/do_simple_trim"] = 1
        except Exception as e:  # JSBSim raises a plain error on a failed trim
            raise TwinError(f"JSBSim trim failed at {altitude_m} m, Mach {mach}: {e}") from None
        self.trim = {s: fdm[f"fcs/{s}-pos-rad"] for s in SURFACES}
        self.trim_alpha_rad = fdm["aero/alpha-rad"]
        self.trim_elevator_cmd = fdm["fcs/elevator-cmd-norm"]
        self.trim_aileron_cmd = fdm["fcs/aileron-cmd-norm"]
        self.trim_rudder_cmd = fdm["fcs/rudder-cmd-norm"]
        self.rate_hz = rate_hz
        self.t0 = fdm.get_sim_time()

    def engage_rig(self, positions_rad: dict[str, float] | None = None) -> None:
        """From now on the aerodynamics use the rig's measured positions."""
        self.set_measured(positions_rad or self.trim)
        self.fdm["twin/use-rig"] = 1

    def set_measured(self, positions_rad: dict[str, float]) -> None:
        for s, v in positions_rad.items():
            self.fdm[f"twin/{s}-meas-rad"] = float(v)

    def pilot(self, elevator: float, aileron: float, rudder: float = 0.0) -> None:
        """Pilot stick and pedal inputs (normalised), added to the trim commands."""
        fdm = self.fdm
        fdm["fcs/elevator-cmd-norm"] = self.trim_elevator_cmd + elevator
        fdm["fcs/aileron-cmd-norm"] = self.trim_aileron_cmd + aileron
        fdm["fcs/rudder-cmd-norm"] = self.trim_rudder_cmd + rudder

    def step(self) -> FlightState:
        """One frame of JSBSim; returns the state after it."""
        if not self.fdm.run():
            raise TwinError("JSBSim stopped running")
        return self.state()

    def step_frozen_state(self) -> FlightState:
        """The current state without stepping (the trim before the flight starts)."""
        return self.state()

    def state(self) -> FlightState:
        fdm = self.fdm
        return FlightState(
            time_s=fdm.get_sim_time() - self.t0,
            qbar_pa=fdm["aero/qbar-psf"] * PSF_PA,
            alpha_rad=fdm["aero/alpha-rad"],
            beta_rad=fdm["aero/beta-rad"],
            mach=fdm["velocities/mach"],
            altitude_m=fdm["position/h-sl-ft"] * FT_M,
            phi_rad=fdm["attitude/phi-rad"],
            theta_rad=fdm["attitude/theta-rad"],
            p_rad_s=fdm["velocities/p-rad_sec"],
            q_rad_s=fdm["velocities/q-rad_sec"],
            r_rad_s=fdm["velocities/r-rad_sec"],
            commands_rad={s: fdm[f"fcs/{s}-pos-rad"] for s in SURFACES},
        )
