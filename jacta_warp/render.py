"""Offscreen rendering of state sequences to an animated GIF (MuJoCo's renderer on EGL or OSMesa).

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported, so ``render_gif_subprocess``
renders in a fresh interpreter with the backend set (EGL, then OSMesa), which also keeps a crashing
GL driver from taking the caller down:

    python -m jacta_warp.render <task> <qpos.npy> <out.gif> [fps]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from jacta_warp.files import write_file
from jacta_warp.task import Task


def render_gif(
    task: Task, qpos: np.ndarray, path: Path, *, fps: float = 10.0, size: tuple[int, int] = (320, 240)
) -> None:
    """Render qpos [T, nq] frames to ``path`` (GIF, written to a temporary file, then renamed).

    Raises RuntimeError with the backend in the message if no OpenGL context can be made.
    """
    m = task.mj_model
    d = mujoco.MjData(m)
    width, height = size
    try:
        renderer = mujoco.Renderer(m, height, width)
    except Exception as err:  # the GL backends raise assorted errors
        backend = os.environ.get("MUJOCO_GL", "default")
        raise RuntimeError(f"no offscreen OpenGL context (MUJOCO_GL={backend}): {err}") from err
    frames = []
    try:
        for q in qpos:
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            renderer.update_scene(d)
            frames.append(Image.fromarray(renderer.render()))
    finally:
        renderer.close()
    write_file(
        path,
        lambda tmp: frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0
        ),
    )


def render_gif_subprocess(task: Task, qpos: np.ndarray, path: Path, fps: float = 10.0, timeout: float = 300.0) -> str:
    """Render in a child process, trying EGL then OSMesa; returns the backend used.

    Raises RuntimeError naming each backend's failure if none works.
    """
    errors = []
    with tempfile.TemporaryDirectory() as tmp:
        frames = Path(tmp) / "qpos.npy"
        np.save(frames, qpos)
        for backend in ("egl", "osmesa"):
            env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
            command = [sys.executable, "-m", "jacta_warp.render", task.name, str(frames), str(path), str(fps)]
            result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
            if result.returncode == 0 and Path(path).is_file():
                return backend
            errors.append(f"{backend}: exit {result.returncode} {result.stderr.strip().splitlines()[-1:]}")
    raise RuntimeError("; ".join(errors))


def _main(argv: list[str]) -> None:
    from jacta_warp.task import load_task

    task_name, frames, out = argv[:3]
    fps = float(argv[3]) if len(argv) > 3 else 10.0
    render_gif(load_task(task_name), np.load(frames), Path(out), fps=fps)


if __name__ == "__main__":
    _main(sys.argv[1:])
