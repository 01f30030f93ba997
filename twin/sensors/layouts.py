"""Declared rows of the station sensors (:mod:`twin.sensors.models`).

Generated into :mod:`twin.sensors.slots`. The sensors of a station are rows of a
(sensors x fields) table, indexed by :data:`SENSORS` codes and :data:`SENSOR_FIELDS` slots.
"""

from __future__ import annotations

from twin.core.layout import Codes, Layout, slot

#: The station's sensors, in the order of their rows and noise samples.
SENSORS = Codes("station sensor", "SEN", ("lc", "pa", "pb", "x"))

SENSOR_FIELDS = Layout("sensor parameters", "SENF", (
    slot("alpha", "1", "first-order low-pass factor per control tick 1 - exp(-2 pi f_b dt)",
         lambda c: c.alpha),
    slot("std", "", "noise standard deviation (the sensor's unit)", lambda c: c.std),
    slot("res", "", "quantisation step (0 = none)", lambda c: c.res),
    slot("off", "", "offset", lambda c: c.off),
))  # fmt: skip

#: The station's latest measured signals (what the supervisor and controller last saw).
MEASUREMENTS = Layout("latest sensor outputs and fed-back signals", "M", (
    slot("flc", "N", "load-cell sensor output"),
    slot("pa", "Pa", "pressure sensor A output"),
    slot("pb", "Pa", "pressure sensor B output"),
    slot("x", "m", "DUT position sensor output"),
    slot("fp", "N", "pressure force from the sensors"),
    slot("fmix", "N", "mix-filter output"),
    slot("ffb", "N", "fed-back force"),
    slot("vest", "m/s", "estimated DUT speed"),
))  # fmt: skip
