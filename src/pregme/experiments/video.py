"""Offscreen video of a flight: the recorded trial replayed in the MuJoCo model, camera following.

The replay sets, at every frame, the base's recorded pose (``p``, ``q``, NED) and the arm's
recorded joint angles (``joint_pos``) on the same model the trial flew (its scenario's payload and
scene), then renders with MuJoCo's offscreen renderer. What the recorded series do not hold is
approximated: a payload that starts in the gripper is drawn held there for the whole flight; a
payload that starts free (``payload_start_p_W``) and the cart are drawn where the scenario puts
them at the start.

Rendering needs an OpenGL backend without a display: ``MUJOCO_GL=egl`` (GPU or Mesa) or
``MUJOCO_GL=osmesa`` (software; Debian package ``libosmesa6``). Because MuJoCo picks its backend
when it is first imported, rendering runs in a fresh worker process with ``MUJOCO_GL`` set:
the user's value if set, else ``egl`` and then ``osmesa`` are tried. Writing MP4 needs the optional
extra ``video`` (imageio with its ffmpeg).
"""

from __future__ import annotations

import json
import multiprocessing
import os
from pathlib import Path
from typing import Any

import numpy as np

from pregme.errors import ConfigError

GL_BACKENDS = ("egl", "osmesa")


def _series_and_scenario(source: Any) -> tuple[dict, str]:
    """(series, scenario) of a TrialResult, a stored trial directory or a TrialSpec (flown first)."""
    from pregme.experiments.sweep import TrialSpec, run_real_trial

    if isinstance(source, TrialSpec):
        source = run_real_trial(source)
    if isinstance(source, (str, os.PathLike)):
        d = Path(source)
        if not (d / "series.npz").is_file():
            raise ConfigError(f"trial={str(d)!r} has no series.npz; expected a stored trial directory")
        with np.load(d / "series.npz") as z:
            series = {k: z[k] for k in z.files}
        meta = d / "record.json" if (d / "record.json").is_file() else d / "summary.json"
        data = json.loads(meta.read_text())
        scenario = data["spec"]["scenario"] if "spec" in data else data["scenario"]
        return series, scenario
    if hasattr(source, "series") and hasattr(source, "scenario"):
        return dict(source.series), str(source.scenario)
    raise ConfigError(f"trial={type(source).__name__} is not valid; expected a TrialResult, a TrialSpec "
                      "or a stored trial directory")


def render_video(source: Any, path: str | os.PathLike, *, fps: float = 30.0, width: int = 640,
                 height: int = 480, distance_m: float = 3.0, speed: float = 1.0) -> Path:
    """Render a flight to an MP4 (or GIF, by the file suffix) with the camera following the base.

    Parameters
    ----------
    source : TrialResult, TrialSpec or path
        The flight: a result, a spec (flown first), or a stored trial directory.
    path : path
        Output video file, ``.mp4`` or ``.gif``.
    fps : float
        Frames per second of the video, in (0, 120].
    width, height : int
        Frame size, pixels, multiples of 16 in [64, 1920] and [64, 1080].
    distance_m : float
        Camera distance from the base, m (> 0).
    speed : float
        Playback speed relative to real time (> 0).

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ConfigError
        Invalid options, or no OpenGL backend could render (the message lists what was tried).
    """
    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise ConfigError(f"--video={str(path)!r} is not valid; expected a file name ending in .mp4 or .gif")
    if not (0 < fps <= 120):
        raise ConfigError(f"fps={fps!r} is not valid; expected a number in (0, 120]")
    for name, v, hi in (("width", width, 1920), ("height", height, 1080)):
        if not (isinstance(v, int) and 64 <= v <= hi and v % 16 == 0):
            raise ConfigError(f"{name}={v!r} is not valid; expected a multiple of 16 in [64, {hi}]")
    if not (distance_m > 0 and np.isfinite(distance_m)):
        raise ConfigError(f"distance_m={distance_m!r} is not valid; expected a finite number > 0")
    if not (speed > 0 and np.isfinite(speed)):
        raise ConfigError(f"speed={speed!r} is not valid; expected a finite number > 0")
    series, scenario = _series_and_scenario(source)
    path.parent.mkdir(parents=True, exist_ok=True)
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else list(GL_BACKENDS)
    errors = []
    job = (series, scenario, str(path), fps, width, height, distance_m, speed)
    for gl in backends:
        err = _in_fresh_process(gl, job)
        if err is None:
            return path
        errors.append(f"MUJOCO_GL={gl}: {err}")
    raise ConfigError("no OpenGL backend could render the video (" + "; ".join(errors) + "); install EGL or "
                      "OSMesa (Debian: libosmesa6) and set MUJOCO_GL")


def gl_backend() -> str | None:
    """The first OpenGL backend that can render a trivial scene here (in a fresh process), or None."""
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else list(GL_BACKENDS)
    for gl in backends:
        if _in_fresh_process(gl, (), _probe) is None:
            return gl
    return None


def _probe() -> str | None:
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
        r = mujoco.Renderer(m, 64, 64)
        r.update_scene(mujoco.MjData(m))
        r.render()
        r.close()
        return None
    except Exception as err:
        return f"{type(err).__name__}: {err}".splitlines()[0]


def _in_fresh_process(gl: str, job: tuple, fn=None) -> str | None:
    """Run ``fn(*job)`` (default: render) in a spawned process whose MuJoCo uses ``gl``; returns
    its result: None on success, else the error."""
    saved = {k: os.environ.get(k) for k in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    os.environ["MUJOCO_GL"] = gl
    os.environ["PYOPENGL_PLATFORM"] = gl
    try:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(1) as pool:
            return pool.apply(fn or _render, job)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _render(series: dict, scenario: str, path: str, fps: float, width: int, height: int,
            distance_m: float, speed: float) -> str | None:
    """Worker: replay and encode. Returns None, or the error as one line."""
    try:
        import mujoco

        from pregme.scenarios import load_scenario
        from pregme.sim import frames
        from pregme.sim.plant import Plant

        sc = load_scenario(scenario)
        payload = None if sc.payload == "none" else sc.payload
        plant = Plant(payload=payload, scene=sc.scene, physics_dt=sc.physics_dt_s)
        m, d = plant.model, plant.data
        base_adr = m.jnt_qposadr[m.body("base").jntadr[0]]
        arm_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in plant.joint_names])
        held = payload if payload is not None and sc.payload_start_p_W is None else None
        if payload is not None and not held:
            plant.place_object(payload, sc.payload_start_p_W)

        t = np.asarray(series["t"], dtype=float)
        frame_t = np.arange(t[0], t[-1], speed / fps)
        renderer = mujoco.Renderer(m, height, width)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = m.body("base").id
        cam.distance, cam.azimuth, cam.elevation = distance_m, 135.0, -20.0
        import imageio.v2 as imageio

        kw = {"fps": fps, "codec": "libx264", "quality": 7} if path.endswith(".mp4") else {"duration": 1 / fps}
        with imageio.get_writer(path, **kw) as writer:
            for tf in frame_t:
                i = min(int(np.searchsorted(t, tf)), t.size - 1)
                if not (np.all(np.isfinite(series["p"][i])) and np.all(np.isfinite(series["q"][i]))):
                    break  # the flight ended in NaN: stop the video there
                d.qpos[base_adr:base_adr + 3] = frames.vec_ned_to_mj(series["p"][i])
                d.qpos[base_adr + 3:base_adr + 7] = frames.quat_ned_to_mj(series["q"][i])
                d.qpos[arm_adr] = series["joint_pos"][i]
                mujoco.mj_kinematics(m, d)
                if held:
                    _hold(m, d, held)
                mujoco.mj_forward(m, d)
                renderer.update_scene(d, camera=cam)
                writer.append_data(renderer.render())
        renderer.close()
        return None
    except Exception as err:  # reported to the parent, which may try another backend
        return f"{type(err).__name__}: {err}".splitlines()[0]


def _hold(m, d, obj: str) -> None:
    """Pose the free body ``obj`` so its grasp site coincides with the gripper's grasp site."""
    import mujoco

    gripper = m.site("grasp").id
    site = m.site(f"{obj}_grasp").id
    R_world_grip = d.site_xmat[gripper].reshape(3, 3)
    R_obj_site = np.zeros(9)
    mujoco.mju_quat2Mat(R_obj_site, m.site_quat[site])
    # world_R_obj = world_R_site * (obj_R_site)^T, with the site frame equal to the gripper's
    R_world_obj = R_world_grip @ R_obj_site.reshape(3, 3).T
    p_world_obj = d.site_xpos[gripper] - R_world_obj @ m.site_pos[site]
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R_world_obj.ravel())
    adr = m.jnt_qposadr[m.joint(f"{obj}_free").id]
    d.qpos[adr:adr + 3] = p_world_obj
    d.qpos[adr + 3:adr + 7] = q
