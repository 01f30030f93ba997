"""``twin fmu export``: an air-load station, or its EMA under test, as an FMI 2.0 co-simulation
FMU built with pythonfmu.

The FMU holds a small Python module (its model class, :class:`~twin.cosim.fmu_station.
StationSlave` or :class:`~twin.cosim.fmu_ema.EMASlave`), the scenario resolved at export
(``resources/scenario.json``: the file's keys merged with what it extends, and the ``--set``
overrides; for the EMA its parameters, ``resources/ema.json``), pythonfmu's Python files and
its binary. What it needs on the importing side is in its model description, its
``documentation/index.html`` and the README: a Python with the twin installed.
"""

from __future__ import annotations

import dataclasses
import html
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from twin.config import parse_overrides, scenario_from_dict
from twin.config.files import find_scenario, read_tree
from twin.core.errors import ScenarioError, TwinError
from twin.cosim.fmu_spec import NEEDS, check_exportable

__all__ = ["export_fmu", "scenario_tree"]

#: pythonfmu builds in a process of its own: in a process that has imported an FMU's own
#: copy of pythonfmu (simulating one of the twin's FMUs), that copy has no binaries to build with
_BUILD = (
    "import sys\n"
    "from pythonfmu import FmuBuilder\n"
    "script, out, data, doc = sys.argv[1:5]\n"
    "print(FmuBuilder.build_FMU(script, dest=out, project_files=[data], "
    "documentation_folder=doc))\n"
)

_SCRIPTS = {
    "station": ("twin_station_fmu", "TwinStation", "StationSlave", "twin.cosim.fmu_station",
                "one air-load station of the Iron Bird twin"),
    "ema": ("twin_ema_fmu", "TwinEMA", "EMASlave", "twin.cosim.fmu_ema",
            "the Iron Bird twin's EMA under test"),
}  # fmt: skip


def _script(model: str) -> str:
    _, cls, base, where, what = _SCRIPTS[model]
    return f'''"""{what} as an FMI 2.0 co-simulation FMU (pythonfmu).

{NEEDS}
"""

try:
    from twin.cosim.fmu_slave import pin_namespace
    from {where} import {base}
except ImportError as error:
    raise ImportError(
        "this FMU runs the Iron Bird twin in the importing tool's Python: install the twin "
        "there (pip install twin)"
    ) from error

pin_namespace(globals())  # pythonfmu 0.7 releases this namespace once per instantiation


class {cls}({base}):
    """{what} (its data: this FMU's resources)."""
'''


def _unflatten(leaves: dict[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for key, leaf in leaves.items():
        *parents, last = key.split(".")
        node = tree
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = leaf.value
    return tree


def scenario_tree(scenario: str | Path) -> dict[str, Any]:
    """A scenario file's tree with what it extends merged in (a self-contained scenario)."""
    leaves = read_tree(find_scenario(scenario))
    leaves.pop("extends", None)
    return _unflatten(leaves)


def _documentation(folder: Path, title: str, description: str) -> None:
    folder.mkdir()
    (folder / "index.html").write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"</head><body><h1>{html.escape(title)}</h1><p>{html.escape(description)}</p>"
        f"<p>{html.escape(NEEDS)}</p></body></html>\n"
    )


def export_fmu(scenario: str | Path, out: str | Path, overrides: list[str] | None = None,
               model: str = "station") -> Path:  # fmt: skip
    """Build the FMU of ``scenario`` (name or path, with ``--set`` style ``overrides``) into
    ``out`` (``.fmu``): its air-load station (``model = "station"``) or its EMA under test
    (``"ema"``). Returns the path written; raises :class:`TwinError` with one line."""
    try:
        import pythonfmu  # noqa: F401 (the build runs in a process of its own)
    except ImportError:
        raise TwinError("twin fmu export needs pythonfmu: pip install 'twin[cosim]'") from None
    out = Path(out)
    if out.suffix != ".fmu":
        raise TwinError(f"{str(out)!r}: the FMU's file name must end in .fmu")
    if model not in _SCRIPTS:
        raise TwinError(f"model {model!r}: must be one of {', '.join(_SCRIPTS)}")
    over = parse_overrides(overrides)
    tree = scenario_tree(scenario)
    sc = scenario_from_dict(tree, source=str(scenario), overrides=over)
    if model == "station":
        check_exportable(sc)
        data = {"tree": tree, "overrides": over, "source": f"{sc.name} (exported)"}
        name = "scenario.json"
    else:
        if sc.kind == "stick" or all(st.part != "ema_station" for st in sc.stations):
            raise ScenarioError(f"scenario {sc.name!r} has no EMA under test (an ema_station)")
        st = next(s for s in sc.stations if s.part == "ema_station")
        data = {"scenario": sc.name, "station": st.name, "control_dt_s": sc.run.control_dt_s,
                "params": dataclasses.asdict(st.ema)}  # fmt: skip
        name = "ema.json"
    module, cls, *_ = _SCRIPTS[model]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="twin-fmu-"))
    try:
        script = tmp / f"{module}.py"
        script.write_text(_script(model))
        try:
            (tmp / name).write_text(json.dumps(data, indent=1))
        except TypeError as e:
            raise ScenarioError(
                f"scenario {sc.name!r}: a value cannot go into the FMU ({e})"
            ) from None
        _documentation(tmp / "doc", f"{cls}: {sc.name}", _SCRIPTS[model][4])
        # the builder imports the model class: the same twin as this process's
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        cmd = [sys.executable, "-c", _BUILD, str(script), str(out.resolve()), str(tmp / name),
               str(tmp / "doc")]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp, timeout=300)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise TwinError(f"building {out}: pythonfmu failed: {last}")
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
