"""Offscreen video of a flight: the recorded trial replayed in the MuJoCo model, camera following.

The replay sets, at every frame, the base's recorded pose (``p``, ``q``, NED), the arm's
recorded joint angles (``joint_pos``) and each object's recorded pose (``obj_<name>_p``,
``obj_<name>_q``: the payload, the cart; see :class:`~pregme.sim.runner.TrialResult`) on the same
model the trial flew (its vehicle, payload and scene), then renders with MuJoCo's offscreen
renderer; so a grasp, a release, a pull look as they happened. Results recorded before the object
poses were (no ``obj_*`` series) replay as they did then, with a warning: a payload that starts in
the gripper is drawn held there for the whole flight, one that starts free
(``payload_start_p_W``) and the cart where the scenario puts them at the start.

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
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pregme.errors import ConfigError

GL_BACKENDS = ("egl", "osmesa")


def _series_and_scenario(source: Any) -> tuple[dict, str, str]:
    """(series, scenario, vehicle) of a TrialResult, a stored trial directory or a TrialSpec (flown first)."""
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
        summary = data.get("summary", data)
        vehicle = (summary.get("info") or {}).get("vehicle") or "paper"
        return series, scenario, str(vehicle)
    if hasattr(source, "series") and hasattr(source, "scenario"):
        info = getattr(source, "info", None) or {}
        return dict(source.series), str(source.scenario), str(info.get("vehicle") or "paper")
    raise ConfigError(f"trial={type(source).__name__} is not valid; expected a TrialResult, a TrialSpec "
                      "or a stored trial directory")


def recorded_objects(series: dict) -> tuple[str, ...]:
    """Names of the objects whose poses the series hold (``obj_<name>_p`` and ``obj_<name>_q``), sorted."""
    return tuple(sorted(k[4:-2] for k in series if k.startswith("obj_") and k.endswith("_p")
                        and k[:-2] + "_q" in series))


def _scene_objects(payload: str | None, scene: str) -> tuple[str, ...]:
    """The objects a plant built with ``payload`` and ``scene`` has (as ``Plant.object_poses_W`` names them)."""
    return tuple(sorted(([payload] if payload else []) + (["cart"] if scene == "cart" else [])))


def _replay_layout(series: dict, scenario: str) -> tuple[str | None, str, tuple[str, ...]]:
    """(payload, scene, objects drawn at their start pose) of the replay model.

    The model has the objects the series recorded (a fault's payload too); for series without
    object poses (results recorded before they were), the scenario's objects, drawn where they start.
    """
    from pregme.scenarios import load_scenario

    sc = load_scenario(scenario)
    recorded = recorded_objects(series)
    if recorded:
        payloads = [o for o in recorded if o != "cart"]
        payload = payloads[0] if payloads else None
        scene = "cart" if "cart" in recorded else sc.scene
        return payload, scene, ()
    payload = None if sc.payload == "none" else sc.payload
    return payload, sc.scene, _scene_objects(payload, sc.scene)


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
    series, scenario, vehicle = _series_and_scenario(source)
    _, _, unrecorded = _replay_layout(series, scenario)
    if unrecorded:
        warnings.warn("the trial's series hold no object poses (recorded before they were); drawn at "
                      f"their start pose for the whole video: {', '.join(unrecorded)} (a payload that "
                      "starts held: in the gripper)", stacklevel=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else list(GL_BACKENDS)
    errors = []
    job = (series, scenario, vehicle, str(path), fps, width, height, distance_m, speed)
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


def _render(series: dict, scenario: str, vehicle: str, path: str, fps: float, width: int, height: int,
            distance_m: float, speed: float) -> str | None:
    """Worker: replay and encode. Returns None, or the error as one line."""
    try:
        import mujoco

        plant, held = replay_plant(series, scenario, vehicle)
        m, d = plant.model, plant.data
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
                if not set_replay_frame(plant, series, i, held):
                    break  # the flight ended in NaN: stop the video there
                renderer.update_scene(d, camera=cam)
                writer.append_data(renderer.render())
        renderer.close()
        return None
    except Exception as err:  # reported to the parent, which may try another backend
        return f"{type(err).__name__}: {err}".splitlines()[0]


def replay_plant(series: dict, scenario: str, vehicle: str = "paper"):
    """The plant a flight is replayed in, and the payload to draw held in the gripper (or None).

    The plant has the objects of the series (:func:`recorded_objects`), posed from them by
    :func:`set_replay_frame`. For series without object poses it has the scenario's objects: a
    payload that starts free is placed where the scenario puts it, one that starts held is
    returned to be drawn in the gripper, the cart stays where the model puts it.
    """
    from pregme.scenarios import load_scenario
    from pregme.sim.plant import Plant

    sc = load_scenario(scenario)
    payload, scene, unrecorded = _replay_layout(series, scenario)
    plant = Plant(vehicle=vehicle, payload=payload, scene=scene, physics_dt=sc.physics_dt_s)
    held = None
    if payload is not None and payload in unrecorded:
        if sc.payload_start_p_W is None:
            held = payload
        else:
            plant.place_object(payload, sc.payload_start_p_W)
    return plant, held


def set_replay_frame(plant, series: dict, i: int, held: str | None = None) -> bool:
    """Pose ``plant``'s MuJoCo data as the flight was at sample ``i``, ready to render.

    Sets the base's pose (``p``, ``q``), the arm's joint angles (``joint_pos``) and every recorded
    object's pose (``obj_<name>_p``, ``obj_<name>_q``; :func:`set_object_pose`), then runs
    ``mj_forward``; ``held`` (series without object poses) is drawn in the gripper.

    Returns
    -------
    bool
        False (and nothing set) if the base's pose at ``i`` is not finite (the flight ended in NaN).
    """
    import mujoco

    from pregme.sim import frames

    p, q = series["p"][i], series["q"][i]
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        return False
    m, d = plant.model, plant.data
    base_adr = m.jnt_qposadr[m.body("base").jntadr[0]]
    d.qpos[base_adr:base_adr + 3] = frames.vec_ned_to_mj(p)
    d.qpos[base_adr + 3:base_adr + 7] = frames.quat_ned_to_mj(q)
    d.qpos[[m.jnt_qposadr[m.joint(n).id] for n in plant.joint_names]] = series["joint_pos"][i]
    for name in recorded_objects(series):
        p_obj, q_obj = series[f"obj_{name}_p"][i], series[f"obj_{name}_q"][i]
        if np.all(np.isfinite(p_obj)) and np.all(np.isfinite(q_obj)):
            set_object_pose(m, d, m.body(name).id, p_obj, q_obj)
    mujoco.mj_kinematics(m, d)
    if held:
        _hold(m, d, held)
    mujoco.mj_forward(m, d)
    return True


def set_object_pose(m, d, body: int, p_W, q_WO) -> None:
    """Set the joints of the world-level body ``body`` so that its frame has the pose ``p_W``, ``q_WO``.

    Parameters
    ----------
    m, d : mujoco.MjModel, mujoco.MjData
        The model and the data to change (``qpos`` only; run ``mj_kinematics`` after).
    body : int
        A body whose parent is the world, with a free joint, or with slide joints followed by at
        most one hinge (the cart: slides x, y, z and a yaw hinge).
    p_W : array_like (3,)
        Position of the body frame's origin, NED, m.
    q_WO : array_like (4,)
        Attitude, scalar-first, body to NED (flipped as the base's: :mod:`pregme.sim.frames`). For a
        hinged body only its turn about the hinge axis is used.

    Raises
    ------
    ConfigError
        If the body's joints are of another kind.
    """
    import mujoco

    from pregme.sim import frames

    p = frames.vec_ned_to_mj(p_W)
    q = frames.quat_ned_to_mj(q_WO)
    q = q / np.linalg.norm(q)
    j0, nj = int(m.body_jntadr[body]), int(m.body_jntnum[body])
    joints = list(range(j0, j0 + nj))
    types = [int(m.jnt_type[j]) for j in joints]
    free, slide, hinge = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_SLIDE),
                          int(mujoco.mjtJoint.mjJNT_HINGE))
    if types == [free]:
        a = m.jnt_qposadr[j0]
        d.qpos[a:a + 3] = p
        d.qpos[a + 3:a + 7] = q
        return
    slides = [j for j, k in zip(joints, types) if k == slide]
    hinges = [j for j, k in zip(joints, types) if k == hinge]
    if (int(m.body_parentid[body]) != 0 or len(hinges) > 1 or len(slides) + len(hinges) != nj
            or (hinges and slides and hinges[0] < slides[-1])):
        raise ConfigError(f"set_object_pose: body {m.body(body).name!r} has joints {types}; valid: one free "
                          "joint, or slides then at most one hinge, on a body in the world")
    R0 = np.zeros(9)
    mujoco.mju_quat2Mat(R0, m.body_quat[body])
    R0 = R0.reshape(3, 3)
    shift = np.zeros(3)
    if hinges:
        h = hinges[0]
        axis = m.jnt_axis[h]
        # q = q0 ⊗ (cos θ/2, sin θ/2 axis): θ from the turn relative to the body's default attitude
        q0_conj = m.body_quat[body] * np.array([1.0, -1.0, -1.0, -1.0])
        q_rel = np.zeros(4)
        mujoco.mju_mulQuat(q_rel, q0_conj, q)
        theta = 2.0 * np.arctan2(q_rel[1:] @ axis, q_rel[0])
        d.qpos[m.jnt_qposadr[h]] = m.qpos0[m.jnt_qposadr[h]] + theta
        # The hinge turns about its anchor (jnt_pos, body frame), which moves the body's origin.
        R_turn = np.zeros(9)
        q_turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(q_turn, axis, theta)
        mujoco.mju_quat2Mat(R_turn, q_turn)
        shift = R0 @ (m.jnt_pos[h] - R_turn.reshape(3, 3) @ m.jnt_pos[h])
    if slides:
        A = np.stack([R0 @ m.jnt_axis[j] for j in slides], axis=1)
        s, *_ = np.linalg.lstsq(A, p - m.body_pos[body] - shift, rcond=None)
        adr = [m.jnt_qposadr[j] for j in slides]
        d.qpos[adr] = m.qpos0[adr] + s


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
