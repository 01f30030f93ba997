"""Every subcommand given bad input ends with one line on stderr and a non-zero exit code,
never a traceback (issue 16); -q and -v; the run's progress bar only on a terminal; runs
without an output folder and the mission's JSBSim aircraft leave nothing in the temp folder."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap

import pytest

import twin
from twin.cli import main
from twin.io.progress import RunProgress


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "run"
    twin.run("ema-locked-step", {"run.duration_s": 0.005}, out)
    return out


def _bad_inputs(run_dir, tmp):
    return [
        (["show", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["run", "ema-locked-step", "--set", "run.duration_s=abc"], "run.duration_s"),
        (["run", "ema-locked-step", "--set", "controler.mode=x"], "did you mean"),
        (["replay", str(tmp / "nope"), "--mp4", str(tmp / "x.mp4")], "no run directory"),
        (["replay", str(run_dir)], "give --mp4 FILE"),
        (["replay", str(run_dir), "--mp4", str(tmp / "x.mp4"), "--width", "641"], "--width 641"),
        (["replay", str(run_dir), "--mp4", str(tmp / "x.mp4"), "--fps", "0"],
         "argument --fps: 0 1/s: must be > 0"),
        (["calibrate", str(run_dir), "--model", "ema", "--start", "rotor_inertia_kg_m2=abc"],
         "--start rotor_inertia_kg_m2='abc': must be a number"),
        (["calibrate", str(tmp / "nope"), "--model", "ema"], "must be a results directory"),
        (["analyze", "linear", "no-such"], "neither a scenario nor a station"),
        (["analyze", "sweep", "no-such"], "unknown scenario"),
        (["campaign", "run", str(tmp / "nope.toml")], "does not exist"),
        (["campaign", "run", "no-such-campaign"], "unknown campaign"),
        (["campaign", "report", str(tmp / "nope")], "not a campaign directory"),
        (["plot", str(tmp / "nope")], "no run directory"),
        (["plot", str(run_dir), "--out", str(tmp / "x.xyz")], "a figure file ending in"),
        (["export", str(tmp / "nope"), "--csv", str(tmp / "x.csv")], "no results file"),
        (["export", str(run_dir), "--mat", str(tmp / "no" / "x.mat")], "no such folder"),
        (["export", str(run_dir), "--csv", str(tmp / "x.csv"), "--station", "sha"],
         "no station 'sha'"),
    ]  # fmt: skip


def test_every_subcommand_fails_on_one_line(run_dir, tmp_path, capsys):
    seen = set()
    for argv, expect in _bad_inputs(run_dir, tmp_path):
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, code, err)
        assert err.count("\n") == 1 and err.startswith("error: "), (argv, err)
        assert expect in err, (argv, err)
        seen.add(" ".join(a for a in argv[:2] if not a.startswith(("/", "-"))).split()[0])
    assert seen >= {"show", "run", "replay", "calibrate", "analyze", "campaign", "plot",
                    "export"}  # fmt: skip


@pytest.mark.parametrize("argv", [["run"], ["calibrate", "x"], ["export", "d"], ["frobnicate"]])
def test_argument_errors_exit_2_without_traceback(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith("error: ")


def test_quiet_and_verbose(tmp_path, capsys):
    over = ["--set", "run.duration_s=0.005"]
    assert main(["run", "ema-locked-step", *over, "--out", str(tmp_path / "a"), "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["-v", "run", "ema-locked-step", *over, "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "status     completed" in out and "built      " in out and "plotted    in" in out
    assert main(["run", "ema-locked-step", *over, "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "status     completed" in out and "built      " not in out


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_only_on_a_terminal():
    tty, pipe = _Terminal(), io.StringIO()
    for stream in (tty, pipe):
        bar = RunProgress(10.0, desc="mission", stream=stream, delay_s=0.0, min_interval_s=0.0)
        for t in (2.5, 5.0, 10.0):
            bar(t)
        bar.close()
    assert pipe.getvalue() == ""
    text = tty.getvalue()
    assert "mission" in text and "s sim" in text and "real-time factor" in text
    assert "10/10" in text  # simulated time reached of the run's duration


def test_temporary_runs_and_jsbsim_aircraft_are_removed_at_exit(tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    code = textwrap.dedent("""
        import twin
        from twin.flight.aircraft import patched_aircraft_root
        out = twin.run("ema-locked-step", {"run.duration_s": 0.002})
        root = patched_aircraft_root()
        assert out.out_dir.is_dir() and (out.out_dir / "results.h5").is_file()
        assert root.is_dir()
        print(out.out_dir, root)
    """)
    env = {**os.environ, "TMPDIR": str(scratch)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    made = r.stdout.split()
    assert all(str(scratch) in p for p in made)  # they were made there ...
    assert list(scratch.iterdir()) == []  # ... and are gone
