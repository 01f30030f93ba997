"""Replays of recorded runs: offscreen MuJoCo rendering to MP4 (with the key signals beside the
frames) and a self-contained meshcat HTML animation.

Both read ``replay.h5`` (MuJoCo qpos at the scenario's replay rate) and ``results.h5`` of a run
directory. Rendering uses MuJoCo's offscreen context; on a machine without a display set
``MUJOCO_GL=egl`` (done here when unset). Shadows and reflections are turned off: with software
rendering (llvmpipe) that is about 8x faster.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from twin.core.errors import TwinError, shown
from twin.io.h5open import open_h5, superblock_flags
from twin.io.rundir import repair_if_killed

#: Frames an MP4 may have (assumed: an hour at 30 fps; a typo in --slowdown or --fps must not
#: render for days)
MAX_FRAMES = 108_000


def _line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


__all__ = ["export_html", "render_mp4"]


def _load(run_dir: Path):
    import mujoco

    from twin.mjcf import load_model

    p = Path(run_dir) / "replay.h5"
    if not p.exists():
        raise TwinError(f"no replay.h5 in {run_dir} (record a run with twin run first)")
    if superblock_flags(p) > 0:
        repair_if_killed(Path(run_dir))
    with open_h5(p) as f:
        try:
            t = f["time"][()]
            q = f["qpos"][()]
            model_name = str(f.attrs["model"])
        except (KeyError, OSError) as e:
            raise TwinError(f"{p}: not a replay file of the twin ({_line(e)})") from None
    if t.ndim != 1 or q.ndim != 2 or len(t) != len(q):
        raise TwinError(f"{p}: time {t.shape} and qpos {q.shape} do not match")
    n = min(len(t), len(q))
    if n == 0:
        raise TwinError(f"{p}: holds no frames (the run ended before its first replay frame)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise TwinError(f"{p}: its time is not finite and increasing")
    try:
        m = load_model(model_name)
    except (TwinError, ValueError, FileNotFoundError) as e:
        raise TwinError(f"{p}: model {shown(model_name)} cannot be loaded ({_line(e)})") from None
    if q.shape[1] != m.nq:
        raise TwinError(f"replay.h5: {q.shape[1]} coordinates, model {model_name} has {m.nq}")
    return m, mujoco.MjData(m), t, q


def _signal_panel(run_dir: Path, width: int, height: int):
    """Pre-rendered plot of the first station's force reference and load-cell force (or the
    stick angles), and the mapping from time to the cursor's pixel column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twin.io.results import load_results

    res = load_results(run_dir)
    st = res.attrs.get("stations", "ema").split(",")[0]
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_axes([0.18, 0.12, 0.78, 0.8])
    if f"{st}.force_ref" in res.channels:
        ax.plot(res.time, res[f"{st}.force_ref"] / 1e3, "k--", lw=1, label="reference")
        ax.plot(res.time, res[f"{st}.force_meas"] / 1e3, lw=1, label="load cell")
        ax.set_ylabel(f"{st} force [kN]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    x0, x1 = ax.get_xlim()
    bbox = ax.get_position()
    plt.close(fig)

    def column(t: float) -> int:
        f = (t - x0) / (x1 - x0)
        return int((bbox.x0 + f * bbox.width) * img.shape[1])

    return img, column


def render_mp4(run_dir: str | Path, out: str | Path, *, width: int = 640, height: int = 360,
               fps: float = 30.0, camera: str | None = None, slowdown: float = 1.0,
               max_frames: int | None = None, panel: bool = True) -> dict:  # fmt: skip
    """Render the recorded run to an MP4; returns frames written and the render rate [fps]."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio_ffmpeg
    import mujoco

    run_dir = Path(run_dir)
    m, d, t, q = _load(run_dir)
    if not (math.isfinite(fps) and fps > 0 and math.isfinite(slowdown) and slowdown > 0):
        raise TwinError(f"fps = {fps!r}, slowdown = {slowdown!r}: must be finite and > 0")
    n = int((t[-1] - t[0]) * slowdown * fps) + 1
    if max_frames is not None:
        n = min(n, max_frames)
    if n > MAX_FRAMES:
        raise TwinError(f"{n} frames ({t[-1] - t[0]:.4g} s x slowdown {slowdown:g} x {fps:g} fps):"
                        f" more than {MAX_FRAMES}; lower --slowdown or --fps")  # fmt: skip
    renderer = mujoco.Renderer(m, height, width)
    cam = -1
    if camera is not None:
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam < 0:
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(m.ncam)]
            raise TwinError(f"camera {camera!r} not in the model; cameras: {names}")
    pw = (-(-(width + int(height * 0.9)) // 16)) * 16 - width  # total width a multiple of 16
    sig, column = _signal_panel(run_dir, pw, height) if panel else (None, None)
    total_w = width + (sig.shape[1] if sig is not None else 0)
    total_w = min(total_w, width + (pw if sig is not None else 0))
    out = Path(out)
    part = out.with_name(f".{out.stem}.part{out.suffix}")  # renamed to out when whole
    writer = imageio_ffmpeg.write_frames(str(part), (total_w, height), fps=fps, codec="libx264",
                                         quality=7, macro_block_size=8)  # fmt: skip
    try:
        writer.send(None)
        t0 = time.perf_counter()
        for k in range(n):
            ts = t[0] + k / (fps * slowdown)
            i = min(int(np.searchsorted(t, ts)), len(t) - 1)
            d.qpos[:] = q[i]
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            frame = renderer.render()
            if sig is not None:
                panel_img = sig.copy()
                c = min(max(column(ts), 0), panel_img.shape[1] - 1)
                panel_img[:, c : c + 2] = (220, 30, 30)
                frame = np.concatenate([frame, panel_img[:height, :pw]], axis=1)
            writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
        writer.close()
        os.replace(part, out)
    except BaseException:
        writer.close()
        part.unlink(missing_ok=True)
        renderer.close()
        raise
    dt = time.perf_counter() - t0
    renderer.close()
    return {"frames": n, "render_fps": n / dt if dt > 0 else float("nan"), "path": str(out)}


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
    m, d, t, q = _load(run_dir)
    proc, zmq_url, _ = start_server()
    try:
        vis = make_visualizer(zmq_url)
        scene = MeshcatScene(m, vis)
        mujoco.mj_forward(m, d)
        scene.update(d)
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
