"""Headless MuJoCo pictures of the iiwa 14 wiping the table (Figure 4.5's optional render).

The kinematics-only model ``mpadapt/models/iiwa14.xml`` gets the scene added in memory: the table top, the
task's items and the sponge on the flange.  Rendering needs an offscreen OpenGL context; with
``MUJOCO_GL=egl`` (set here unless the caller chose another backend) MuJoCo renders without a display.
Where that fails, :func:`render_frames` raises :class:`RenderUnavailable` with the reason.
"""

from __future__ import annotations

import os

import numpy as np

from mpadapt.kinematics import MJCF_PATH

__all__ = ["RenderUnavailable", "scene_xml", "render_frames"]


class RenderUnavailable(RuntimeError):
    """MuJoCo is missing or cannot open an offscreen OpenGL context here; ``install`` says what enables it."""

    def __init__(self, reason, install=""):
        super().__init__(reason)
        self.install = install


def scene_xml(task):
    """The iiwa 14 model with the table, the items and the sponge (MJCF text)."""
    xml = MJCF_PATH.read_text()
    z = task.table_height
    sponge = (f'<geom name="sponge" type="sphere" pos="0 0 {0.126 + task.sponge_offset:.4f}" '
              f'size="{task.sponge_radius:.4f}" rgba="1 0.85 0.1 1" contype="0" conaffinity="0"/>')
    site = xml.index('<site name="flange"')
    end = xml.index("/>", site) + 2
    xml = xml[:end] + "\n" + sponge + xml[end:]
    # the table top is drawn 1 mm high so that it does not flicker against the floor plane at z = 0
    items = [f'<geom name="table" type="box" pos="0.55 0 {z - 0.019:.4f}" size="0.3 0.45 0.02" '
             'rgba="0.55 0.42 0.3 1" contype="0" conaffinity="0"/>']
    for i, (x, y, yaw, sx, sy, h) in enumerate(task.boxes):
        items.append(f'<geom name="box{i}" type="box" pos="{x} {y} {z + h / 2}" size="{sx / 2} {sy / 2} {h / 2}" '
                     f'euler="0 0 {yaw}" rgba="0.2 0.45 0.8 1" contype="0" conaffinity="0"/>')
    for i, (x, y, r, h) in enumerate(task.cylinders):
        items.append(f'<geom name="cyl{i}" type="cylinder" pos="{x} {y} {z + h / 2}" size="{r} {h / 2}" '
                     'rgba="0.2 0.6 0.4 1" contype="0" conaffinity="0"/>')
    i = xml.rindex("</worldbody>")
    return xml[:i] + "\n".join(items) + "\n" + xml[i:]


def render_frames(task, configurations, width=420, height=320):
    """Render the arm in a few configurations.

    Parameters
    ----------
    task : TableWipe
    configurations : array, shape (n_frames, 7)
        Joint angles [rad].
    width, height : int

    Returns
    -------
    images : array, shape (n_frames, height, width, 3), uint8

    Raises
    ------
    RenderUnavailable
        If MuJoCo is not installed or cannot render offscreen.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError as exc:
        raise RenderUnavailable(f"mujoco is not installed ({exc})", "pip install 'mpadapt[mujoco]'") from None
    try:
        model = mujoco.MjModel.from_xml_string(scene_xml(task))
        data = mujoco.MjData(model)
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001  (any GL or model failure means: no picture here)
        raise RenderUnavailable(f"MuJoCo cannot render offscreen here ({type(exc).__name__}: {exc})",
                                "apt install libegl1 (MUJOCO_GL=egl), or libosmesa6 with MUJOCO_GL=osmesa") from None
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.5, -0.03, 0.05)
    cam.distance, cam.azimuth, cam.elevation = 0.8, 180.0, -50.0
    images = []
    try:
        for q in np.asarray(configurations, dtype=float):
            data.qpos[:7] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return np.stack(images)
