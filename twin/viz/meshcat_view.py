"""meshcat views of the twin: the MJCF's geoms as meshcat objects, posed from MuJoCo's state,
live during a run or as a self-contained HTML animation of a recorded one.

The server is :mod:`twin.viz.meshcat_server` (loopback only, both ports). Loads are shown by
colouring each station's load cylinder from blue (no load) to red (the DUT's stall load).
"""

from __future__ import annotations

import re
import subprocess
import sys
import time

import meshcat
import meshcat.geometry as g
import meshcat.transformations as tf
import meshcat.visualizer
import mujoco
import numpy as np

from twin.core.errors import TwinError

__all__ = ["LiveView", "MeshcatScene", "close_visualizer", "start_server", "stop_server"]

_GEOM = mujoco.mjtGeom


def start_server(timeout_s: float = 20.0) -> tuple[subprocess.Popen, str, str]:
    """Start the loopback-only meshcat server; returns (process, zmq_url, web_url)."""
    cmd = [sys.executable, "-m", "twin.viz.meshcat_server"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    zmq_url = web_url = None
    t0 = time.time()
    while time.time() - t0 < timeout_s and (zmq_url is None or web_url is None):
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        m = re.match(r"(zmq_url|web_url)=(\S+)", line.strip())
        if m and m.group(1) == "zmq_url":
            zmq_url = m.group(2)
        elif m:
            web_url = m.group(2)
    if zmq_url is None or web_url is None:
        stop_server(proc)
        raise TwinError("the meshcat server did not start")
    return proc, zmq_url, web_url


def stop_server(proc: subprocess.Popen) -> None:
    """Stop a server from :func:`start_server` and release its pipe."""
    proc.kill()
    proc.wait(timeout=10)
    if proc.stdout is not None:
        proc.stdout.close()


class _Window(meshcat.visualizer.ViewerWindow):
    """meshcat's window, closing the socket it replaces (0.3.2 reconnects once and leaks it)."""

    def connect_zmq(self):
        old = getattr(self, "zmq_socket", None)
        if old is not None:
            old.close(linger=0)
        super().connect_zmq()


def make_visualizer(zmq_url: str) -> meshcat.Visualizer:
    """A Visualizer on our (loopback) server."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; we print ours
        window = _Window(zmq_url, start_server=False, server_args=[])
    return meshcat.Visualizer(window=window)


def close_visualizer(vis: meshcat.Visualizer) -> None:
    """Close the Visualizer's ZMQ socket (meshcat 0.3.2 leaves it to the garbage collector)."""
    sock = getattr(getattr(vis, "window", None), "zmq_socket", None)
    if sock is not None:
        sock.close(linger=0)


def _colour(rgba) -> int:
    r, gg, b = (int(255 * max(0.0, min(1.0, c))) for c in rgba[:3])
    return (r << 16) | (gg << 8) | b


class MeshcatScene:
    """The model's geoms in a meshcat Visualizer (planes and invisible geoms left out)."""

    def __init__(self, model: mujoco.MjModel, vis: meshcat.Visualizer, root: str = "twin"):
        self.model = model
        self.vis = vis
        self.root = root
        self.geoms: list[tuple[int, str]] = []
        self.static: list[int] = []
        self.bodies: dict[int, str] = {}
        self.load_geoms: dict[str, list[int]] = {}
        for i in range(model.ngeom):
            if model.body_weldid[model.geom_bodyid[i]] == 0:
                self.static.append(i)
            rgba = (
                model.mat_rgba[model.geom_matid[i]]
                if model.geom_matid[i] >= 0
                else (model.geom_rgba[i])
            )
            t = int(model.geom_type[i])
            if rgba[3] == 0 or t == int(_GEOM.mjGEOM_PLANE):
                continue
            size = model.geom_size[i]
            if t == int(_GEOM.mjGEOM_BOX):
                geo = g.Box(2 * size[:3])
            elif t == int(_GEOM.mjGEOM_SPHERE):
                geo = g.Sphere(size[0])
            elif t in (int(_GEOM.mjGEOM_CYLINDER), int(_GEOM.mjGEOM_CAPSULE)):
                geo = g.Cylinder(2 * size[1], size[0])  # meshcat cylinders run along y
            elif t == int(_GEOM.mjGEOM_ELLIPSOID):
                geo = g.Ellipsoid(size[:3])
            else:
                continue
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or f"geom{i}"
            b = int(model.geom_bodyid[i])
            path = f"{root}/body{b}/{name}"
            alpha = float(rgba[3])  # the aircraft outline of the display model is see-through
            see = {} if alpha >= 1.0 else {"transparent": True, "opacity": alpha}
            mat = g.MeshLambertMaterial(color=_colour(rgba), **see)
            vis[path].set_object(geo, mat)
            local = tf.quaternion_matrix(model.geom_quat[i])
            local[:3, 3] = model.geom_pos[i]
            if t in (int(_GEOM.mjGEOM_CYLINDER), int(_GEOM.mjGEOM_CAPSULE)):
                local = local @ tf.rotation_matrix(np.pi / 2, [1, 0, 0])  # meshcat axis y -> z
            vis[path].set_transform(local)
            self.geoms.append((i, path))
            self.bodies.setdefault(b, f"{root}/body{b}")
            m = re.match(r"(?:(\w+?)_)?load_barrel_tube$", name)
            if m:
                self.load_geoms.setdefault(m.group(1) or "", []).append(i)
        self._posed_static = False

    def transforms(self, data: mujoco.MjData) -> list[tuple[str, np.ndarray]]:
        """World poses of the bodies that carry geoms (the geoms sit under them)."""
        out = []
        for b, path in self.bodies.items():
            mat = np.eye(4)
            mat[:3, :3] = data.xmat[b].reshape(3, 3)
            mat[:3, 3] = data.xpos[b]
            out.append((path, mat))
        return out

    def update(self, data: mujoco.MjData, loads: dict[str, float] | None = None) -> None:
        """Pose the bodies (those welded to the world only the first time) and colour the
        load cylinders by their load fraction."""
        for (b, _), (path, mat) in zip(self.bodies.items(), self.transforms(data), strict=True):
            if self.model.body_weldid[b] != 0 or not self._posed_static:
                self.vis[path].set_transform(mat)
        self._posed_static = True
        for station, frac in (loads or {}).items():
            for i in self.load_geoms.get(station, []):
                f = max(0.0, min(1.0, abs(frac)))
                path = dict(self.geoms)[i]
                self.vis[path].set_property("color", [float(f), 0.2, float(1.0 - f), 1.0])

    def set_time(self, t: float) -> None:
        """Show the simulation time on a small board above the rig."""
        import base64
        import io

        from PIL import Image, ImageDraw

        img = Image.new("RGB", (256, 64), (255, 255, 255))
        ImageDraw.Draw(img).text((10, 20), f"t = {t:8.3f} s", fill=(0, 0, 0))
        buf = io.BytesIO()
        img.save(buf, format="PNG")
        tex = g.ImageTexture(image=g.PngImage(buf.getvalue()))
        self.vis[f"{self.root}_time"].set_object(g.Box([0.6, 0.001, 0.15]),
                                                 g.MeshLambertMaterial(map=tex))  # fmt: skip
        self.vis[f"{self.root}_time"].set_transform(tf.translation_matrix([0, 0, 0.6]))
        del base64


class LiveView:
    """Live meshcat view of a running simulation, updated at most ``rate_hz`` (wall clock)."""

    def __init__(self, model: mujoco.MjModel, rate_hz: float = 2.0, stall_load_n: float = 40e3):
        self.proc, self.zmq_url, self.web_url = start_server()
        self.vis = make_visualizer(self.zmq_url)
        self.scene = MeshcatScene(model, self.vis)
        self.period = 1.0 / rate_hz
        self.last = 0.0
        self.stall = stall_load_n
        self.updates = 0

    def maybe_update(self, t_sim: float, data: mujoco.MjData, loads: dict[str, float]) -> None:
        now = time.perf_counter()
        if now - self.last < self.period:
            return
        self.last = now
        self.scene.update(data, {k: v / self.stall for k, v in loads.items()})
        if self.updates % 2 == 0:  # the time board (a PNG texture) once a second at 2 Hz
            self.scene.set_time(t_sim)
        self.updates += 1

    def close(self) -> None:
        close_visualizer(self.vis)
        stop_server(self.proc)
