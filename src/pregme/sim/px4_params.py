"""PX4 parameters for flying one of our vehicles with ``pregme px4-sim`` (docs/px4.md).

:func:`px4_parameters` derives them from the vehicle table and the scenario's sensor settings, so
they never drift from the simulated vehicle; ``src/pregme/models/px4_<vehicle>.params`` are the
files for the shipped vehicles with the default sensor settings (a test checks they are what
this module writes; ``pregme px4-sim SCENARIO --write-params FILE`` writes one for any).

The file is a PX4 shell script of ``param set NAME VALUE`` lines: pasted into the ``pxh>`` shell
of a running PX4 SITL they take effect and are saved with its parameters (restart PX4 once for
the ones read at boot); the lines are also valid in an airframe file of your own PX4 tree. Names are those of PX4 v1.14 and later (control allocation ``CA_*``,
``EKF2_EV_CTRL``); v1.13, the paper's release, took the geometry from a mixer file and the
vision settings from ``EKF2_AID_MASK``/``EKF2_HGT_MODE`` (noted in the file).

What is in it:

* the airframe: outputs 1-N = motors 1-N (``PWM_MAIN_FUNCn``; PX4's simulator sends output i as
  ``controls[i]``, non-reversible motors scaled to [0, 1]), ``CA_*`` rotor count and positions (FRD, m, from the base's centre of mass), thrust
  axes of tilted rotors (``CA_ROTORn_AX/AY/AZ``, FRD unit vectors; left at PX4's default
  (0, 0, -1) for upright ones), moment
  coefficients (``KM``, + for counter-clockwise rotors), thrust coefficient ``CT`` = the rotor's
  full thrust (N at output 1), and ``THR_MDL_FAC`` for the ESC curve: our curve
  ``T = T_max (r + (1 − r) u)²`` is, above its idle thrust, exactly PX4's ``(1 − f) u + f u²``
  with ``f = (1 − r) / (1 + r)`` (a linear curve: ``f = 0``);
* the gains our Baseline I (``px4``, :mod:`pregme.controllers.px4`) flies with: PX4 v1.13's
  defaults, ``MPC_XY_P`` as set there, the rate gains multiplied by its rescale factors
  (``PGM_RATE_SCALE_*``: normalised-torque units of this airframe), ``MPC_THR_HOVER`` at its hover
  thrust;
* EKF2 on motion capture: vision horizontal and vertical position and yaw, vision height
  reference, ``EKF2_EV_DELAY`` = the mocap latency (PX4 stamps the frames on arrival), no GPS,
  no magnetometer fusion (heading from the mocap); one IMU at 250 Hz; no RC or GCS required;
  ``SENS_EN_*SIM`` off (our HIL_SENSOR carries baro and mag).
"""

from __future__ import annotations

from pathlib import Path

from pregme.controllers.base import hover_command, motor_thrust_N
from pregme.scenarios.sensors import SensorConfig


def px4_parameters(vehicle: str = "paper", sensors: SensorConfig | None = None) -> list[tuple[str, float | int, str]]:
    """``[(name, value, comment)]`` for ``vehicle`` (see the module docstring)."""
    from pregme.controllers.px4 import PX4_PARAMS
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant
    from pregme.sim.ulog import controller_parameters

    cfg = sensors or SensorConfig()
    v = Plant(vehicle=vehicle).vehicle_info
    out: list[tuple[str, float | int, str]] = []
    add = lambda n, x, c="": out.append((n, x, c))  # noqa: E731
    add("CA_AIRFRAME", 0, "multirotor")
    n = v.n_rotors
    add("CA_ROTOR_COUNT", n, "PX4 quad-X order: front-right, rear-left, front-left, rear-right" if n == 4
        else "the vehicle file's rotor order")
    for i, (p, spin) in enumerate(zip(v.rotor_pos_B, v.rotor_spin)):
        add(f"CA_ROTOR{i}_PX", round(float(p[0]), 6), "m, FRD from the base's centre of mass")
        add(f"CA_ROTOR{i}_PY", round(float(p[1]), 6))
        add(f"CA_ROTOR{i}_PZ", round(float(p[2]), 6))
        if v.rotor_axis_B is not None:  # tilted: the thrust axis (PX4's default is (0, 0, -1), upright)
            a = v.rotor_axis_B[i]
            add(f"CA_ROTOR{i}_AX", round(float(a[0]), 6), "thrust axis, FRD unit vector")
            add(f"CA_ROTOR{i}_AY", round(float(a[1]), 6))
            add(f"CA_ROTOR{i}_AZ", round(float(a[2]), 6))
        add(f"CA_ROTOR{i}_KM", round(float(spin * v.yaw_moment_coeff_m), 6), "drag torque / thrust, + CCW")
        add(f"CA_ROTOR{i}_CT", round(float(v.thrust_max_N), 6), "N at output 1")
    for i in range(n):   # simulator_mavlink sends output i as HIL_ACTUATOR_CONTROLS.controls[i]
        add(f"PWM_MAIN_FUNC{i + 1}", 101 + i, f"Motor {i + 1} (SITL; HITL: HIL_ACT_FUNC{i + 1})" if i == 0 else "")
    r = v.esc_omega_min_ratio
    add("THR_MDL_FAC", 0.0 if r is None else round((1.0 - r) / (1.0 + r), 6),
        "linear thrust" if r is None else f"ESC curve with omega_min/omega_max = {r:g}")
    # Baseline I's gains (its v1.13 defaults, rescaled rate gains, hover thrust).
    p = controller_parameters(make_controller("px4", v), v)
    scale = {"ROLL": p["PGM_RATE_SCALE_R"], "PITCH": p["PGM_RATE_SCALE_P"], "YAW": p["PGM_RATE_SCALE_Y"]}
    for name in PX4_PARAMS:
        val = p[name]
        note = ""
        for axis, s in scale.items():
            if name.startswith(f"MC_{axis}RATE_") and name[-2:] in ("_P", "_I", "_D"):
                val, note = val * s, f"v1.13 default x {s:.4f} (controllers/px4.py rescale)"
        add(name, round(float(val), 6), note)
    hover_u = hover_command(v)
    t0, t1 = float(motor_thrust_N(0.0, v)), float(motor_thrust_N(1.0, v))
    add("MPC_THR_HOVER", round((float(motor_thrust_N(hover_u, v)) - t0) / (t1 - t0), 6),
        "collective thrust at hover, PX4's normalised units")
    add("MPC_USE_HTE", 1, "hover thrust estimator on")
    # EKF2 on motion capture (v1.13: EKF2_AID_MASK 24 (vision position + yaw), EKF2_HGT_MODE 3).
    add("EKF2_EV_CTRL", 11, "vision: horizontal position, vertical position, yaw (no velocity sent)")
    add("EKF2_HGT_REF", 3, "height reference: vision")
    add("EKF2_EV_DELAY", round(1000.0 * cfg.mocap_latency_s, 3), "ms: the mocap latency (frames are stamped on arrival)")
    add("EKF2_EV_NOISE_MD", 0, "noise from the message's covariance, bounded below by EKF2_EVP/EVA_NOISE")
    add("EKF2_EVP_NOISE", 0.01, "m")
    add("EKF2_EVA_NOISE", 0.02, "rad")
    add("EKF2_EV_POS_X", 0.0, "the mocap measures the base's centre of mass")
    add("EKF2_EV_POS_Y", 0.0)
    add("EKF2_EV_POS_Z", 0.0)
    add("EKF2_GPS_CTRL", 0, "no GPS")
    add("EKF2_MAG_TYPE", 5, "no magnetometer fusion: heading from the mocap")
    add("EKF2_MULTI_IMU", 0, "one IMU (HIL_SENSOR id 0)")
    add("SENS_IMU_MODE", 1, "the sensors module publishes the one IMU (with EKF2_MULTI_IMU 0)")
    add("SYS_HAS_MAG", 0)
    add("SYS_HAS_GPS", 0)
    add("SENS_EN_GPSSIM", 0, "v1.14+: our HIL_SENSOR carries baro and mag; no synthetic sensors")
    add("SENS_EN_BAROSIM", 0)
    add("SENS_EN_MAGSIM", 0)
    add("IMU_INTEG_RATE", 250, "Hz: pregme px4-sim's sensor rate")
    add("COM_ARM_WO_GPS", 1)
    add("COM_RC_IN_MODE", 4, "no RC (v1.13: 1)")
    add("NAV_RCL_ACT", 0)
    add("COM_RCL_EXCEPT", 4, "no RC-loss failsafe in offboard")
    add("NAV_DLL_ACT", 0, "no ground station needed")
    add("COM_OF_LOSS_T", 1.0, "s: offboard setpoints lost -> failsafe")
    add("COM_DISARM_PRFLT", 60.0, "s: stay armed on the stand until offboard take-off")
    return out


def format_parameters(rows, title: str) -> str:
    lines = ["#!/bin/sh", f"# {title}", "# Written by pregme.sim.px4_params (docs/px4.md); PX4 v1.14+ names.", ""]
    for name, value, comment in rows:
        v = f"{value:g}" if isinstance(value, float) else str(value)
        if comment:  # on its own line: a command line takes no comment in PX4's shell
            lines.append(f"# {name}: {comment}")
        lines.append(f"param set {name} {v}")
    return "\n".join(lines) + "\n"


def write_px4_parameters(path, vehicle: str = "paper", sensors: SensorConfig | None = None,
                         title: str | None = None) -> Path:
    path = Path(path)
    path.write_text(format_parameters(px4_parameters(vehicle, sensors),
                                      title or f"pregme vehicle {vehicle!r} for PX4 SITL/HITL via pregme px4-sim"))
    return path


def shipped_parameters_path(vehicle: str) -> Path:
    from pregme import models

    return Path(models.__file__).parent / f"px4_{vehicle}.params"
