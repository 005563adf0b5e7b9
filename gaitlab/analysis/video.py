"""Videos and stills of recorded rollouts (MuJoCo's offscreen renderer, a camera following the
pelvis)."""

from __future__ import annotations

import gc
import os
import pathlib
import sys

import mujoco
import numpy as np

from gaitlab.errors import GaitlabError

WIDTH, HEIGHT = 640, 480
FPS = 25  # frames per second of a video (recorded states are subsampled)
CAMERA_DISTANCE_M = 3.2
CAMERA_AZIMUTH_DEG = 135.0
CAMERA_ELEVATION_DEG = -15.0


def frames(model: mujoco.MjModel, qpos: np.ndarray, width: int = WIDTH, height: int = HEIGHT):
    """Yield (height, width, 3) uint8 images of qpos (T, NQ), a camera following the pelvis."""
    data = mujoco.MjData(model)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = (
        CAMERA_DISTANCE_M,
        CAMERA_AZIMUTH_DEG,
        CAMERA_ELEVATION_DEG,
    )
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            cam.lookat[:] = [q[0], q[1], 0.8 * q[2]]
            renderer.update_scene(data, camera=cam)
            yield renderer.render().copy()
    finally:
        renderer.close()


def check_renderer() -> None:
    """GaitlabError unless MuJoCo's offscreen renderer starts on this machine (its OpenGL
    backend is MUJOCO_GL: egl, osmesa or glfw), so that a command can refuse a video before
    the simulation it would film rather than fail after it."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>"
    )
    hook, sys.unraisablehook = sys.unraisablehook, lambda unraisable: None
    try:  # a renderer that failed to start complains again when collected: keep that quiet
        try:
            mujoco.Renderer(model, height=8, width=8).close()
            problem = None
        except Exception as err:
            problem = f"{type(err).__name__}: {err}"
        gc.collect()
    finally:
        sys.unraisablehook = hook
    if problem is not None:
        raise GaitlabError(
            f"video: MuJoCo's offscreen renderer does not start here (MUJOCO_GL="
            f"{os.environ.get('MUJOCO_GL', '(unset)')}; {problem}); install its "
            "OpenGL library (libEGL for egl, libOSMesa for osmesa) or leave the "
            "video out"
        )


def video(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    fps: float,
    path,
    still_s: float | None = None,
    still_path=None,
) -> None:
    """Write an mp4 of qpos (T, NQ) sampled at fps [1/s] in a scene (`scene_model` or the
    flat floor); optionally a PNG still of the frame at still_s [s]."""
    import imageio.v2 as imageio

    path = pathlib.Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"video: expected a .mp4 file name, got {str(path)!r}")
    still_index = None if still_s is None else min(int(round(still_s * fps)), len(qpos) - 1)
    with imageio.get_writer(
        path, fps=fps, codec="libx264", quality=7, macro_block_size=16
    ) as writer:
        for i, image in enumerate(frames(model, qpos)):
            writer.append_data(image)
            if i == still_index:
                imageio.imwrite(still_path, image)
