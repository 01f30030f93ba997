"""The twin as a new user gets it: the wheel built from this tree, installed (not editable) into a
fresh virtualenv, used from another folder: ``twin list`` shows the shipped scenarios (package
data), a user's folder in ``TWIN_SCENARIO_PATH`` comes first, and a short station scenario runs.

The virtualenv is made with ``--system-site-packages`` and the wheel installed with
``--no-index``: the dependencies come from the test machine's environment (pip checks that
each declared one is there), nothing is downloaded. The wheel is built without build isolation
from a copy of the sources, so the tree under test is left as it is.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TWIN_SCENARIO_PATH")}
    env.setdefault("MUJOCO_GL", "egl")
    env.update(extra)
    return env


def _run(cmd: list[str], cwd: Path, **extra: str) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, cwd=cwd, env=_env(**extra), capture_output=True, text=True,
                       timeout=600)  # fmt: skip
    assert r.returncode == 0, f"{cmd} exited {r.returncode}:\n{r.stdout}\n{r.stderr}"
    return r


@pytest.mark.slow
def test_wheel_installs_and_runs_from_anywhere(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "twin", src / "twin",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))  # fmt: skip
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
          "-w", str(dist), str(src)], cwd=tmp_path)  # fmt: skip
    (wheel,) = dist.glob("twin-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    py = env_dir / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "-q", "--no-index", str(wheel)], cwd=tmp_path)
    _run([str(py), "-m", "pip", "check"], cwd=tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import twin; print(twin.__file__)"], cwd=work).stdout.strip()
    assert Path(where).is_relative_to(env_dir), where  # the wheel's twin, not the source tree

    twin = str(env_dir / "bin" / "twin")
    listed = _run([twin, "list"], cwd=work).stdout.splitlines()
    names = [line.split()[0] for line in listed]
    shipped = sorted(p.stem for p in (ROOT / "twin" / "scenarios").glob("*.toml"))
    assert sorted(names) == shipped
    assert not any("(invalid" in line for line in listed)

    # a user's folder first: its own scenario, extending a shipped one, and a shadowing name
    user = tmp_path / "my-scenarios"
    user.mkdir()
    (user / "my-step.toml").write_text(
        'extends = "ema-locked-step"\ndescription = "my short step"\n[run]\nduration_s = 0.01\n'
    )
    (user / "ema-dut-step.toml").write_text(
        'extends = "ema-locked-step"\ndescription = "mine, not the shipped one"\n'
    )
    listed = _run([twin, "list"], cwd=work, TWIN_SCENARIO_PATH=str(user)).stdout
    assert "my short step" in listed
    assert "mine, not the shipped one" in listed

    _run([twin, "run", "my-step", "--out", "runs/a"], cwd=work, TWIN_SCENARIO_PATH=str(user))
    summ = json.loads((work / "runs" / "a" / "summary.json").read_text())
    assert summ["status"] == "completed"
    assert summ["sim_time_s"] == pytest.approx(0.01, abs=1e-12)
    assert (work / "runs" / "a" / "results.h5").stat().st_size > 0
    assert summ["versions"]["twin"] == "0.1.0"
