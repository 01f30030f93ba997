"""What the twin's FMUs share: pythonfmu's slave with units and a complete model structure.

pythonfmu (0.7) writes neither units nor ``ModelStructure/InitialUnknowns``; :class:`TwinSlave`
declares every real variable with its SI unit (``UnitDefinitions`` with the base-unit exponents
of :mod:`twin.cosim.units`), writes start values at full precision and lists the outputs as
initial unknowns, so that fmpy's model-description validation passes.

The FMU runs in the importing tool's process: pythonfmu's binary calls the Python that loaded
it (or starts one), which must have the twin installed; its resources carry the model's data
(the resolved scenario) and pythonfmu's own Python files.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
)
from pythonfmu.variables import ScalarVariable

from twin.cosim.units import base_unit

__all__ = ["TwinSlave", "UnitReal", "pin_namespace"]


class UnitReal(Real):
    """A real variable with its SI unit and a start value written at full precision."""

    def __init__(self, name: str, unit: str, start: float | None = None, **kwargs: Any) -> None:
        super().__init__(name, start=start, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        parent = ScalarVariable.to_xml(self)
        attrib = {}
        if self.start is not None:
            attrib["start"] = repr(float(self.start))
        if self.unit not in ("", "1"):
            attrib["unit"] = self.unit
        SubElement(parent, "Real", attrib)
        return parent


#: pythonfmu 0.7's binary releases one reference too many to the FMU module's namespace (the
#: dict it searches for the model class) at every instantiation: freed while the module still
#: holds it, the next instantiation in the process fails ("module has no attribute") or crashes.
#: The FMU's module pins its namespace here when it is imported (:func:`pin_namespace`) and
#: each instance takes the module out of ``sys.modules``, so that every instantiation imports
#: a fresh, pinned module.
_PINNED: list[dict] = []


def pin_namespace(namespace: dict) -> None:
    """Keep one reference to an FMU module's namespace (see :data:`_PINNED`)."""
    _PINNED.append(namespace)


class TwinSlave(Fmi2Slave):
    """pythonfmu's slave with units, full-precision starts and initial unknowns."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        sys.modules.pop(type(self).__module__, None)  # the next instance imports it afresh

    def add(self, kind: str, name: str, causality: str, getter: Callable[[], Any],
            setter: Callable[[Any], None] | None = None, unit: str = "",
            description: str = "") -> None:  # fmt: skip
        """Register variable ``name`` (``kind`` "real", "integer" or "boolean"; causality
        "input", "output" or "parameter") with its getter, setter and unit."""
        caus = Fmi2Causality[causality]
        kw: dict[str, Any] = {"causality": caus, "description": description or None,
                              "getter": getter, "setter": setter}  # fmt: skip
        if causality == "parameter":
            kw["variability"] = Fmi2Variability.fixed
            kw["initial"] = Fmi2Initial.exact
        elif causality == "output":
            kw["variability"] = Fmi2Variability.discrete if kind != "real" else None
        else:
            kw["variability"] = Fmi2Variability.discrete if kind != "real" else None
        kw = {k: v for k, v in kw.items() if v is not None}
        if kind == "real":
            var: ScalarVariable = UnitReal(name, unit, **kw)
        elif kind == "integer":
            var = Integer(name, **kw)
        else:
            var = Boolean(name, **kw)
        self.register_variable(var, nested=False)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        root = super().to_xml(model_options or {})
        # start values at full precision (pythonfmu asks the getters for them)
        units: dict[str, tuple[dict[str, int], float]] = {}
        for v in self.vars.values():
            if isinstance(v, UnitReal):
                if ScalarVariable.requires_start(v):
                    v.start = float(v.getter())
                if v.unit not in ("", "1"):
                    units[v.unit] = base_unit(v.unit)
        variables = root.find("ModelVariables")
        for i, v in enumerate(self.vars.values()):
            variables[i] = v.to_xml()
        if units:
            defs = Element("UnitDefinitions")
            for name, (exps, factor) in sorted(units.items()):
                u = SubElement(defs, "Unit", {"name": name})
                attrib = {k: str(e) for k, e in exps.items()}
                if factor != 1.0:
                    attrib["factor"] = repr(factor)
                SubElement(u, "BaseUnit", attrib)
            cs = list(root).index(root.find("CoSimulation"))
            root.insert(cs + 1, defs)
        structure = root.find("ModelStructure")
        outputs = [i + 1 for i, v in enumerate(self.vars.values())
                   if v.causality == Fmi2Causality.output]  # fmt: skip
        if outputs:
            init = SubElement(structure, "InitialUnknowns")
            for index in outputs:
                SubElement(init, "Unknown", {"index": str(index)})
        return root
