"""Parameter sets of the flight side of a mission (flight condition, manoeuvre, surfaces)."""

from __future__ import annotations

from dataclasses import dataclass

from twin.core.params import ParamSet, param
from twin.flight.hinge_moments import SurfaceParams

__all__ = ["FlightParams", "LoaderFlightParams", "ManoeuvreParams", "default_surfaces"]


@dataclass(frozen=True)
class FlightParams(ParamSet):
    """Flight condition and the exchange with the rig."""

    altitude_m: float = param(5000.0, "m", "[AL] 6.4: 5000 m", ge=0.0, le=15000.0)
    mach: float = param(0.7, "1", "[AL] 6.4: Mach 0.7", gt=0.1, lt=1.5)
    rate_hz: float = param(125.0, "Hz", "assumed: JSBSim frame rate (>= 120 Hz)", ge=120.0)
    settle_s: float = param(0.3, "s", "assumed: rig settles on the trim before the flight",
                            ge=0.0)  # fmt: skip
    dut_max_load_n: float = param(40.0e3, "N", "[AL] 3.2: the DUTs' stall load (F_max)", gt=0.0)
    deflection_limit_rad: float = param(
        0.28,
        "rad",
        "assumed: surface command limit, inside the rig's +-18 deg load-stroke stops",
        gt=0.0,
        le=0.31,
    )


@dataclass(frozen=True)
class ManoeuvreParams(ParamSet):
    """Pilot inputs over flight time (normalised stick/pedal, added to the trim), linear
    between breakpoints."""

    times_s: tuple = param((0.0, 1.0), "s", "scenario", kind=tuple, ge=0.0)
    elevator: tuple = param((0.0, 0.0), "1", "scenario: pitch stick", kind=tuple, ge=-1.0,
                            le=1.0)  # fmt: skip
    aileron: tuple = param((0.0, 0.0), "1", "scenario: roll stick", kind=tuple, ge=-1.0, le=1.0)
    rudder: tuple = param((0.0, 0.0), "1", "scenario: pedals", kind=tuple, ge=-1.0, le=1.0)

    def _check(self) -> None:
        n = len(self.times_s)
        for name in ("elevator", "aileron", "rudder"):
            if len(getattr(self, name)) != n:
                self._fail(name, f"must have as many entries as times_s ({n})")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            self._fail("times_s", "must increase strictly")


def default_surfaces() -> dict[str, SurfaceParams]:
    return {
        "elevator": SurfaceParams(),
        "aileron": SurfaceParams(
            area_m2=1.95,
            chord_m=0.55,
            local_alpha="wing",
            downwash_gradient=0.0,
            ch_alpha_1_rad=-0.12,
            ch_delta_1_rad=-0.35,
            max_deflection_rad=0.375,
        ),
        "rudder": SurfaceParams(
            area_m2=1.08,
            chord_m=0.8,
            local_alpha="fin",
            downwash_gradient=0.0,
            ch_alpha_1_rad=-0.10,
            ch_delta_1_rad=-0.30,
            max_deflection_rad=0.524,
        ),
    }


@dataclass(frozen=True)
class LoaderFlightParams(ParamSet):
    """The light aircraft whose stick is followed (JSBSim c172p, trimmed)."""

    altitude_m: float = param(1000.0, "m", "assumed", ge=0.0, le=4000.0)
    airspeed_m_s: float = param(55.0, "m/s", "assumed: c172p cruise (107 kt)", gt=20.0, lt=80.0)
    rate_hz: float = param(125.0, "Hz", "assumed", ge=100.0)
