"""Visual inspection (issue 8): the meshcat server is loopback-only, the exported HTML draws the
rig in a real browser, MP4 replays render offscreen, the live view runs."""

import os
import shutil
import socket
import subprocess

import numpy as np
import pytest

import twin
from twin.viz.meshcat_view import LiveView, start_server, stop_server
from twin.viz.replay import export_html, render_mp4

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} has them) listening on ``port``."""
    out = []
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(name):
            continue
        with open(name) as f:
            lines = f.read().splitlines()[1:]
        for line in lines:
            parts = line.split()
            addr, state = parts[1], parts[3]
            if state == "0A" and int(addr.split(":")[1], 16) == port:
                out.append(addr.split(":")[0])
    return out


def _other_addresses() -> list[str]:
    addrs = set()
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            addrs.add(info[4][0])
    except OSError:
        pass
    try:
        out = subprocess.run(["hostname", "-I"], capture_output=True, text=True).stdout
        addrs.update(out.split())
    except OSError:
        pass
    return [a for a in addrs if ":" not in a and not a.startswith("127.")]


def test_meshcat_server_is_reachable_on_loopback_only():
    proc, zmq_url, web_url = start_server()
    try:
        ports = [int(zmq_url.rsplit(":", 1)[1]), int(web_url.split(":")[2].split("/")[0])]
        for port in ports:
            local = _listening(port)
            assert local, f"nothing listens on {port}"
            assert all(a == "0100007F" for a in local), (port, local)  # 127.0.0.1 only
            with socket.create_connection(("127.0.0.1", port), timeout=2):
                pass
            for addr in _other_addresses():
                with pytest.raises(OSError):
                    socket.create_connection((addr, port), timeout=2).close()
    finally:
        stop_server(proc)


@pytest.fixture(scope="module")
def mission_run(tmp_path_factory):
    out = twin.run("mission-roll-pitch", {"run.duration_s": 0.5}, tmp_path_factory.mktemp("m"))
    assert out.summary["status"] == "completed"
    return out.out_dir


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_exported_html_draws_the_rig_in_chromium(mission_run, tmp_path):
    html = export_html(mission_run, tmp_path / "rig.html", max_frames=20)
    png = tmp_path / "shot.png"
    subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,600",
         "--virtual-time-budget=5000", f"--screenshot={png}", f"file://{html}"],
        capture_output=True, timeout=120, check=False,
    )  # fmt: skip
    import imageio.v2 as imageio

    img = np.asarray(imageio.imread(png))[:, :, :3].astype(float)
    assert img.shape[0] > 100 and img.std() > 10.0  # not a blank page
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 150) & (g > 50) & (g < 150) & (b < 90)  # the load cylinders' paint
    assert orange.sum() > 200, orange.sum()


# imageio-ffmpeg leaves its ffmpeg pipes to the garbage collector (third-party)
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_mp4_replay_renders_offscreen(mission_run, tmp_path):
    out = tmp_path / "replay.mp4"
    r = render_mp4(mission_run, out, width=320, height=180, fps=20, camera="overview",
                   max_frames=10)  # fmt: skip
    assert r["frames"] == 10 and r["render_fps"] > 0
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(out))
    try:
        meta = next(gen)
        frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3)
                  for f in gen]  # fmt: skip
    finally:
        gen.close()
    assert len(frames) == 10
    assert tuple(meta["size"]) == (320, 180)  # --width and --height are the video's
    assert frames[5].std() > 5.0  # a scene, not a black frame


def test_iron_bird_display_model_poses_the_recorded_state():
    """The replay's aircraft layout has the physics model's joints, in the same order, so a
    recorded qpos means the same there; only the stations' places differ."""
    import mujoco

    from twin.mjcf import load_model
    from twin.viz.replay import STATION_LABELS, display_model

    phys, disp = load_model("iron_bird"), display_model("iron_bird")
    names = [[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
             for m in (phys, disp)]  # fmt: skip
    assert names[0] == names[1] and phys.nq == disp.nq
    np.testing.assert_array_equal(phys.jnt_qposadr, disp.jnt_qposadr)
    d = mujoco.MjData(disp)
    mujoco.mj_forward(disp, d)
    centre = {}
    for st in STATION_LABELS:
        b = mujoco.mj_name2id(disp, mujoco.mjtObj.mjOBJ_BODY, f"{st}_surface")
        centre[st] = d.xpos[b]
    # as on the aircraft: flaperons ahead of the tails, left (+y) and right, rudder above
    assert centre["ohl"][0] > centre["ihl"][0] + 2.0 and centre["ohr"][0] > centre["ihr"][0] + 2.0
    assert centre["ohl"][1] > 2.0 > -2.0 > centre["ohr"][1]
    assert centre["ihl"][1] > 0.0 > centre["ihr"][1]
    assert centre["rud"][2] > centre["ihl"][2] + 0.5


@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_stick_runs_record_a_replay(tmp_path):
    out = twin.run("stick-low-damping", {"run.duration_s": 0.5}, tmp_path / "s").out_dir
    import h5py

    res = twin.load_results(out)
    with h5py.File(out / "replay.h5", "r") as f:
        t, q = f["time"][()], f["qpos"][()]
    assert q.shape == (len(t), 1) and len(t) >= 49  # 100 Hz over 0.5 s
    i = np.searchsorted(res.time, t)
    np.testing.assert_array_equal(res.time[i], t)
    np.testing.assert_array_equal(q[:, 0], res["stick.theta"][i])  # the stick angle itself
    assert np.ptp(q[:, 0]) > 0.05  # it moves
    r = render_mp4(out, tmp_path / "stick.mp4", width=320, height=180, fps=20, max_frames=4)
    assert r["frames"] == 4


def test_live_view_follows_a_run(tmp_path):
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    sim = create_experiment(load_scenario("ema-locked-step"))
    view = LiveView(sim.model, rate_hz=50.0)

    try:
        out = sim.run(tmp_path, view=view)
    finally:
        view.close()
    assert out.summary["status"] == "completed"
    assert view.updates >= 1


STATION_PREFIXES = ("ihl", "ihr", "ohl", "ohr", "rud")


def test_plot_out_is_where_the_figures_go_for_every_kind(mission_run, tmp_path):
    from twin.cli import main

    station = twin.run("ema-locked-step", {"run.duration_s": 0.01}, tmp_path / "st").out_dir
    stick = twin.run("stick-low-damping", {"run.duration_s": 0.2}, tmp_path / "sk").out_dir
    for run, name in ((station, "station"), (stick, "stick"), (mission_run, "mission")):
        out = tmp_path / "figs" / f"{name}.png"
        out.parent.mkdir(exist_ok=True)
        assert main(["plot", str(run), "--out", str(out)]) == 0
        assert out.stat().st_size > 10_000, name
    made = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert made == sorted(["station.png", "stick.png", "mission.png",
                           *(f"mission-station_{s}.png" for s in STATION_PREFIXES)])  # fmt: skip
    assert main(["plot", str(station), "--out", str(tmp_path / "figs" / "a.pdf")]) == 0
    assert (tmp_path / "figs" / "a.pdf").read_bytes()[:4] == b"%PDF"
