"""The light aircraft whose stick the control loader renders ([CL]; JSBSim ``c172p``, trimmed).

Once per flight frame the model stick's elevator deflection goes in as the elevator command
about the trim; the dynamic pressure and the angle of attack come back for the elevator's hinge
moment. JSBSim's units stay here (feet, knots, psf).
"""

from __future__ import annotations

import jsbsim

from twin.flight.aircraft import FT_M, PSF_PA, quiet_stdout

__all__ = ["KT_MS", "LightAircraft"]

KT_MS = 0.514444  # m/s per knot


class LightAircraft:
    """JSBSim's ``c172p`` trimmed at ``altitude_m`` and ``airspeed_m_s``, stepped at ``rate_hz``.

    Attributes after construction: ``trim_elevator_cmd`` [1], ``trim_alpha_rad``,
    ``qbar_pa``, ``alpha_rad`` and ``theta_rad`` of the trimmed state.
    """

    def __init__(self, altitude_m: float, airspeed_m_s: float, rate_hz: float) -> None:
        with quiet_stdout():
            fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model("c172p")
        fdm.set_dt(1.0 / rate_hz)
        fdm["ic/h-sl-ft"] = altitude_m / FT_M
        fdm["ic/vc-kts"] = airspeed_m_s / KT_MS
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["simulation/do_simple_trim"] = 1
        self.fdm = fdm
        self.trim_elevator_cmd = fdm["fcs/elevator-cmd-norm"]
        self.trim_alpha_rad = fdm["aero/alpha-rad"]
        self.qbar_pa = fdm["aero/qbar-psf"] * PSF_PA
        self.alpha_rad = self.trim_alpha_rad
        self.theta_rad = fdm["attitude/theta-rad"]

    def step(self, elevator_rad: float, elevator_max_rad: float) -> None:
        """One frame with the elevator ``elevator_rad`` about the trim (of ``elevator_max_rad``
        full travel); updates ``qbar_pa``, ``alpha_rad`` and ``theta_rad``."""
        fdm = self.fdm
        fdm["fcs/elevator-cmd-norm"] = self.trim_elevator_cmd + elevator_rad / elevator_max_rad
        fdm.run()
        self.qbar_pa = fdm["aero/qbar-psf"] * PSF_PA
        self.alpha_rad = fdm["aero/alpha-rad"]
        self.theta_rad = fdm["attitude/theta-rad"]
