"""Replays of recorded runs: offscreen MuJoCo rendering to MP4 (with the key signals of every
station beside the scene) and a self-contained meshcat HTML animation.

Both read ``replay.h5`` (MuJoCo qpos at the scenario's replay rate) and ``results.h5`` of a run
directory; every kind records one (air-load stations, the mission's five stations, the control
loader). The five-station rig is shown as it is laid out under the aircraft
(``twin/mjcf/iron_bird/display.xml``: the stations at the horizontal tails, the wing flaperons
and the fin, each labelled), the same joints as the physics model so the recorded state poses
it. Rendering uses MuJoCo's offscreen context; on a machine without a display set
``MUJOCO_GL=egl`` (done here when unset). Shadows and reflections are turned off: with software
rendering (llvmpipe) that is about 8x faster.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from twin.core.errors import TwinError, shown
from twin.io.h5open import open_h5, superblock_flags
from twin.io.rundir import repair_if_killed

#: Frames a replay may have (assumed: an hour at 30 fps; a typo in --slowdown or --fps must not
#: render for days)
MAX_FRAMES = 108_000


def _line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


__all__ = ["STATION_LABELS", "display_model", "export_html", "render_mp4"]

#: Labels of the Iron Bird's stations in the replay (prefix -> text).
STATION_LABELS = {
    "ihl": "ihl: horizontal tail left (SHA)",
    "ihr": "ihr: horizontal tail right (SHA)",
    "ohl": "ohl: flaperon left (EMA)",
    "ohr": "ohr: flaperon right (EMA)",
    "rud": "rud: rudder (SHA)",
}
#: Default camera of a replayed model (others: the free camera)
_CAMERAS = {"iron_bird": "iron_bird", "stick": "overview"}


def display_model(part: str):
    """The model a replay of ``part`` shows: its ``display.xml`` when it has one (the Iron
    Bird's aircraft layout: same joints, other station positions), else its scene."""
    import mujoco

    from twin.mjcf import MJCF_DIR, load_model, update_screw_invweight

    path = MJCF_DIR / part / "display.xml"
    if not path.is_file():
        return load_model(part)
    m = mujoco.MjModel.from_xml_path(str(path))
    update_screw_invweight(m)
    return m


def _load(run_dir: Path):
    import mujoco

    run_dir = Path(run_dir)
    p = run_dir / "replay.h5"
    if not p.exists():
        if not run_dir.is_dir():
            raise TwinError(f"no run directory {str(run_dir)!r}")
        if (run_dir / "results.h5").exists():
            raise TwinError(f"{run_dir} has results but no replay.h5 (recorded by twin run of "
                            "this version for every kind: run the scenario again)")  # fmt: skip
        raise TwinError(f"no replay.h5 in {run_dir} (record a run with twin run first)")
    if superblock_flags(p) > 0:
        repair_if_killed(run_dir)  # a killed run: its files open in every tool from here on
    with open_h5(p) as f:
        try:
            t = f["time"][()]
            q = f["qpos"][()]
            model_name = str(f.attrs["model"])
        except (KeyError, OSError) as e:
            raise TwinError(f"{p}: not a readable replay file ({_line(e)})") from None
    if t.ndim != 1 or q.ndim != 2 or len(t) != len(q):
        raise TwinError(f"{p}: time {t.shape} and qpos {q.shape} do not match")
    if len(t) < 1:
        raise TwinError(f"{p}: no frames recorded")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise TwinError(f"{p}: its time is not finite and increasing")
    try:
        m = display_model(model_name)
    except (TwinError, ValueError, KeyError, FileNotFoundError) as e:
        raise TwinError(f"{p}: model {shown(model_name)} cannot be loaded ({_line(e)})") from None
    if q.shape[1] != m.nq:
        raise TwinError(f"replay.h5: {q.shape[1]} coordinates, model {model_name} has {m.nq}")
    return m, mujoco.MjData(m), t, q, model_name


def _signal_panel(run_dir: Path, width: int, height: int):
    """Pre-rendered small multiples of the key signals, one row per station (force reference
    and load-cell force; the stick's angle and its model's), and the mapping from time to the
    cursor's pixel column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twin.io.results import load_results

    res = load_results(run_dir, lazy=True)
    stations = [s for s in res.attrs.get("stations", "").split(",") if s]
    rows = []
    for st in stations:
        if f"{st}.force_ref" in res.channels:
            curves = [(f"{st}.force_ref", "reference", "k--"),
                      (f"{st}.force_meas", "load cell", "C0-")]  # fmt: skip
            rows.append((st, curves, 1e-3, "force [kN]"))
        elif f"{st}.theta" in res.channels:
            rows.append((st, [(f"{st}.theta_model", "model stick", "k--"),
                              (f"{st}.theta", "stick", "C0-")], 1.0, "angle [rad]"))  # fmt: skip
    n = max(len(rows), 1)
    fig, axes = plt.subplots(n, 1, figsize=(width / 100, height / 100), dpi=100, sharex=True,
                             squeeze=False)  # fmt: skip
    axes = axes[:, 0]
    small = 7 if n > 2 else 8
    for ax, (st, curves, scale, ylabel) in zip(axes, rows, strict=False):
        for key, label, style in curves:
            ax.plot(res.time, np.asarray(res[key]) * scale, style, lw=0.9, label=label)
        ax.set_ylabel(f"{st}\n{ylabel}", fontsize=small)
        ax.tick_params(labelsize=small - 1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=small - 1, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2,
                   frameon=False, borderaxespad=0.1)  # fmt: skip
    axes[-1].set_xlabel("time [s]", fontsize=small)
    fig.subplots_adjust(left=0.2, right=0.97, top=1 - 28 / height, bottom=36 / height,
                        hspace=0.12)  # fmt: skip
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    ax = axes[-1]
    x0, x1 = ax.get_xlim()
    bbox = ax.get_position()
    top, bottom = axes[0].get_position().y1, axes[-1].get_position().y0
    plt.close(fig)
    h = img.shape[0]
    span = (int((1 - top) * h), int((1 - bottom) * h))

    def column(t: float) -> int:
        f = (t - x0) / (x1 - x0)
        return int((bbox.x0 + f * bbox.width) * img.shape[1])

    return img, column, span


def _label_overlay(m, d, cam: int, width: int, height: int, model_name: str):
    """Station labels drawn where each station stands in the camera's image: (RGB, mask) or
    None. A fixed camera and fixed station bases: computed once."""
    import mujoco
    from PIL import Image, ImageDraw, ImageFont

    if model_name != "iron_bird" or cam < 0:
        return None
    mujoco.mj_forward(m, d)
    pos, mat = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
    f = 0.5 * height / np.tan(np.radians(m.cam_fovy[cam]) / 2)
    img = Image.new("RGBA", (width, height), (0, 0, 0, 0))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=max(11, height // 40))
    for st, text in STATION_LABELS.items():
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(m.ngeom)]
        geoms = [i for i, g in enumerate(names) if g.startswith(st + "_")]
        if not geoms:
            continue
        p = d.geom_xpos[geoms].mean(axis=0)
        p[2] = d.geom_xpos[geoms, 2].max() + 0.35  # above the station's highest part
        c = mat.T @ (p - pos)  # camera frame: x right, y up, looking along -z
        if c[2] >= 0:
            continue
        u, v = width / 2 + f * c[0] / -c[2], height / 2 - f * c[1] / -c[2]
        box = draw.textbbox((u, v), text, font=font, anchor="mb")
        u += max(0.0, 4 - box[0]) - max(0.0, box[2] - (width - 4))  # keep it in the image
        box = draw.textbbox((u, v), text, font=font, anchor="mb")
        draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(255, 255, 255, 200))
        draw.text((u, v), text, fill=(20, 20, 20, 255), font=font, anchor="mb")
    a = np.asarray(img)
    return a[:, :, :3].astype(np.float32), a[:, :, 3:4].astype(np.float32) / 255.0


def render_mp4(run_dir: str | Path, out: str | Path, *, width: int = 960, height: int = 540,
               fps: float = 30.0, camera: str | None = None, slowdown: float = 1.0,
               max_frames: int | None = None, panel: bool = True,
               progress: Callable[[int, int], None] | None = None) -> dict:  # fmt: skip
    """Render the recorded run to an MP4 of ``width`` x ``height`` pixels (the scene, and with
    ``panel`` the signals beside it in the right ~40 %); ``progress(k, n)`` after each frame.

    Returns
    -------
    dict
        ``frames`` written, ``render_fps`` [1/s], ``path``, ``width``, ``height`` [px].
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 64 or v > 4096 or v % 2:
            raise TwinError(f"--{name} {v!r} px: must be an even number of pixels in 64..4096 "
                            "(H.264 video)")  # fmt: skip
    for name, v in (("fps", fps), ("slowdown", slowdown)):
        if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
            raise TwinError(f"--{name} {v!r}: must be a positive number")
    import imageio_ffmpeg
    import mujoco

    run_dir = Path(run_dir)
    m, d, t, q, model_name = _load(run_dir)
    pw = 2 * round(0.2 * width) if panel else 0  # the panel's share: ~40 %, an even width
    sw = width - pw
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), sw)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    cam = -1
    camera = camera or _CAMERAS.get(model_name)
    if camera is not None:
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam < 0:
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(m.ncam)]
            raise TwinError(f"camera {camera!r} not in the model; cameras: {names}")
    sig, column, span = _signal_panel(run_dir, pw, height) if panel else (None, None, None)
    n = int((t[-1] - t[0]) * slowdown * fps) + 1
    if max_frames is not None:
        n = min(n, max_frames)
    if n > MAX_FRAMES:
        raise TwinError(f"{n} frames ({t[-1] - t[0]:.4g} s x slowdown {slowdown:g} x {fps:g} fps):"
                        f" more than {MAX_FRAMES}; lower --slowdown or --fps")  # fmt: skip
    renderer = mujoco.Renderer(m, height, sw)
    labels = _label_overlay(m, d, cam, sw, height, model_name)
    out = Path(out)
    part = out.with_name(f".{out.stem}.part{out.suffix}")  # renamed to out when whole
    writer = imageio_ffmpeg.write_frames(str(part), (width, height), fps=fps, codec="libx264",
                                         quality=7, macro_block_size=2)  # fmt: skip
    writer.send(None)
    t0 = time.perf_counter()
    whole = False
    try:
        for k in range(n):
            ts = t[0] + k / (fps * slowdown)
            i = min(int(np.searchsorted(t, ts)), len(t) - 1)
            d.qpos[:] = q[i]
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            frame = renderer.render()
            if labels is not None:
                rgb, alpha = labels
                frame = (frame * (1 - alpha) + rgb * alpha).astype(np.uint8)
            if sig is not None:
                panel_img = sig.copy()
                c = min(max(column(ts), 0), panel_img.shape[1] - 2)
                panel_img[span[0] : span[1], c : c + 2] = (220, 30, 30)
                frame = np.concatenate([frame, panel_img[:height, :pw]], axis=1)
            writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
            if progress is not None:
                progress(k + 1, n)
        whole = True
    finally:
        writer.close()
        renderer.close()
        if whole:
            os.replace(part, out)
        else:
            part.unlink(missing_ok=True)
    dt = time.perf_counter() - t0
    return {"frames": n, "render_fps": n / dt if dt > 0 else float("nan"), "path": str(out),
            "width": width, "height": height}  # fmt: skip


def _meshcat_camera(vis, m, d, camera: str | None) -> None:
    """Point meshcat's orbit camera as the model's default MuJoCo camera looks: its position
    and field of view, the orbit target where its line of sight passes nearest the model's
    centre. (meshcat's own default, 3 m from the origin, sees the Iron Bird's aircraft layout
    from inside the fuselage.)"""
    import meshcat.transformations as tf
    import mujoco

    if camera is None:
        return
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        return
    pos = d.cam_xpos[cam].copy()
    forward = -d.cam_xmat[cam].reshape(3, 3)[:, 2]  # a MuJoCo camera looks along its -z
    dist = max(float(np.dot(m.stat.center - pos, forward)), 0.1 * float(m.stat.extent))
    target = pos + dist * forward
    off = pos - target
    vis["/Cameras/default"].set_transform(tf.translation_matrix(target))
    # the camera's frame under /Cameras/default/rotated is three.js's: y up (MuJoCo's z)
    obj = vis["/Cameras/default/rotated/<object>"]
    obj.set_property("position", [float(off[0]), float(off[2]), float(-off[1])])
    obj.set_property("fov", float(m.cam_fovy[cam]))


def export_html(run_dir: str | Path, out: str | Path, *, fps: float = 25.0,
                max_frames: int | None = None) -> Path:  # fmt: skip
    """A self-contained meshcat animation of the recorded run (opens without a server)."""
    import meshcat.animation as anim_mod
    import mujoco

    from twin.viz.meshcat_view import (
        MeshcatScene,
        close_visualizer,
        make_visualizer,
        start_server,
        stop_server,
    )

    run_dir = Path(run_dir)
    m, d, t, q, model_name = _load(run_dir)
    proc, zmq_url, _ = start_server()
    try:
        vis = make_visualizer(zmq_url)
        scene = MeshcatScene(m, vis)
        mujoco.mj_forward(m, d)
        scene.update(d)
        _meshcat_camera(vis, m, d, _CAMERAS.get(model_name))
        anim = anim_mod.Animation(default_framerate=fps)
        n = int((t[-1] - t[0]) * fps) + 1
        if max_frames is not None:
            n = min(n, max_frames)
        if n > MAX_FRAMES:
            raise TwinError(f"{n} frames ({t[-1] - t[0]:.4g} s x {fps:g} fps): more than "
                            f"{MAX_FRAMES}; lower --fps")  # fmt: skip
        for k in range(n):
            i = min(int(np.searchsorted(t, t[0] + k / fps)), len(t) - 1)
            d.qpos[:] = q[i]
            mujoco.mj_forward(m, d)
            with anim.at_frame(vis, k) as frame:
                for (b, _), (path, mat) in zip(scene.bodies.items(), scene.transforms(d),
                                               strict=True):  # fmt: skip
                    if m.body_weldid[b] != 0:
                        frame[path].set_transform(mat)
        vis.set_animation(anim, play=True, repetitions=0)
        html = vis.static_html()
        close_visualizer(vis)
    finally:
        stop_server(proc)
    out = Path(out)
    part = out.with_name(f".{out.stem}.part{out.suffix}")
    try:
        part.write_text(html)
        os.replace(part, out)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return out
