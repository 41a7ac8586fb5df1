"""Pictures of the environment: MuJoCo's offscreen renderer, or its viewer window.

``rgb_array`` renders the current state with :class:`mujoco.Renderer` into an (H, W, 3) uint8
frame, from a camera looking at the arm, with the force on the EE drawn as an arrow (1 mm per N,
the recordings' scale). On a machine without a display set ``MUJOCO_GL=egl`` (GPU or CPU EGL)
or ``MUJOCO_GL=osmesa`` **before** MuJoCo is first imported: MuJoCo picks its OpenGL platform
then. ``human`` opens :func:`mujoco.viewer.launch_passive` and needs a display.
"""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np

from rfp_sim.errors import RfpSimError

ARROW_M_PER_N = 1e-3
_ARROW_RGBA = np.array([1.0, 0.3, 0.1, 1.0], dtype=np.float32)


def _camera() -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.6)
    cam.distance, cam.azimuth, cam.elevation = 2.4, 135.0, -20.0
    return cam


class FrameRenderer:
    """Offscreen frames of ``model`` at ``width`` × ``height`` pixels."""

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 360) -> None:
        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except (mujoco.FatalError, ImportError, RuntimeError, OSError) as err:  # no GL platform
            raise RfpSimError(f"cannot create MuJoCo's offscreen renderer ({err}); without a "
                              "display, set MUJOCO_GL=egl (or osmesa) before Python starts"
                              ) from None
        self._camera = _camera()

    def render(self, data: mujoco.MjData, ee_world: np.ndarray, f_world: np.ndarray
               ) -> np.ndarray:
        """(H, W, 3) uint8 frame of ``data``'s state with the force arrow at the EE."""
        self._renderer.update_scene(data, camera=self._camera)
        scene = self._renderer.scene
        if np.any(f_world) and scene.ngeom < scene.maxgeom:
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                                np.zeros(9), _ARROW_RGBA)
            tail = np.asarray(ee_world, dtype=float) - ARROW_M_PER_N * np.asarray(f_world)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.01, tail,
                                 np.asarray(ee_world, dtype=float))
            scene.ngeom += 1
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()


class Viewer:
    """MuJoCo's interactive viewer, synced at each environment step (needs a display)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        import mujoco.viewer

        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                     or os.environ.get("WAYLAND_DISPLAY")):
            raise RfpSimError("render_mode 'human' needs a display (DISPLAY is not set); use "
                              "render_mode='rgb_array' with MUJOCO_GL=egl instead")
        try:
            self._handle = mujoco.viewer.launch_passive(model, data)
        except (RuntimeError, ImportError, OSError) as err:  # no display, no GLFW
            raise RfpSimError(f"render_mode 'human' needs a display ({err}); use "
                              "render_mode='rgb_array' with MUJOCO_GL=egl instead") from None

    def render(self) -> None:
        self._handle.sync()

    def close(self) -> None:
        self._handle.close()
