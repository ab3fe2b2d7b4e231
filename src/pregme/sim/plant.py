"""The physical vehicle in MuJoCo: rotors with motor lag, arm joint PID, payloads, ground truth.

The motor lag and the joint PID are MuJoCo actuators (``model_builder._add_actuators``), so a
:meth:`Plant.step` of ``n`` physics steps is one ``mj_step`` call, and the ground truth is
computed from MuJoCo's quantities only when it is asked for.

Everything this class exposes is in the controller's frames (world NED, body FRD, scalar-first
quaternions, SI units, see :mod:`pregme.sim.frames`); MuJoCo's z-up frames stay inside.

Timing of :class:`TruthState`: after :meth:`Plant.step`, the *state* (``t, p_W, v_W, q_WB,
omega_B, joint_pos, joint_vel``) is the one at the end of the step; the *accelerations* and
everything computed from them (``a_W, omega_dot_B, specific_force_B, delta_v_W, delta_w_B``) are
those MuJoCo computed for the step just taken, i.e. at the state at its start (``t - dt``) with the
rotor thrusts and joint torques applied during the step. With the semi-implicit Euler integrator
these are exactly the accelerations that moved the state through the step. The end-effector
quantities ``ee_*`` are evaluated at the step's start too.

Ground-truth coupling, in the paper's definitions (DESIGN.md), with the *nominal* total mass
``m = VehicleInfo.mass_total_kg`` (base, arm and gripper) and base inertia ``I``::

    delta_v_W = a_W - (g n - T R n / m)
    delta_w_B = omega_dot_B - I^-1 (tau_B - omega_B x I omega_B)

so a carried payload, contact and cart forces all appear in ``delta`` as disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pregme.vehicle import ArmInfo, ArmLinkInfo, VehicleInfo
from pregme.errors import ConfigError
from pregme.sim import frames
from pregme.sim import model_builder as mb
from pregme.sim.model_error import split_model_error
from pregme.scenarios.plant_effects import AIR_DENSITY, ROTOR_RADIUS_M, ROTOR_THRUST_COEFF, load_plant

# Downwash (Plant._apply_downwash): the fully contracted wake's radius R / sqrt(2) (momentum
# theory), its edge a linear ramp over +-0.15 R, v_h^2 = T / (2 rho pi R^2).
_WAKE_R = ROTOR_RADIUS_M / math.sqrt(2.0)
_WAKE_EDGE = 0.15 * ROTOR_RADIUS_M
_ROTOR_R2 = ROTOR_RADIUS_M * ROTOR_RADIUS_M
_VH_FACTOR = 1.0 / (2.0 * AIR_DENSITY * math.pi * ROTOR_RADIUS_M * ROTOR_RADIUS_M)
AERO_PERIOD_S = 0.004   # the aerodynamic forces are recomputed at most this often (at commands)
SERVO_UPDATE_S = 0.004  # the runner's arm reference period (runner.ARM_REF_PERIOD_S): one servo update each

_N = np.array([0.0, 0.0, 1.0])  # the paper's n = e3 (NED down)
_FLIP_MJ = np.array([1.0, -1.0, -1.0])        # frames.vec_mj_to_ned as a factor
_QFLIP_MJ = np.array([1.0, 1.0, -1.0, -1.0])  # frames.quat_mj_to_ned as a factor


def _rest_specific_force_per_g(q_WB: np.ndarray) -> np.ndarray:
    """Specific force per unit g of a body at rest, FRD: ``R^T (-n)``, the third row of R, negated."""
    w, x, y, z = q_WB.tolist()
    return -np.array([2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)])


@dataclass(frozen=True)
class TruthState:
    """The simulator's true state after one physics step (NED/FRD, SI). See the module docstring for timing.

    Attributes
    ----------
    t : float
        Simulation time, s.
    p_W, v_W : ndarray (3,)
        Position (m) and velocity (m/s) of the base's centre of mass, NED.
    a_W : ndarray (3,)
        Acceleration of the base's centre of mass in the last step, NED, m/s².
    q_WB : ndarray (4,)
        Attitude of the base, scalar-first, FRD body to NED.
    omega_B, omega_dot_B : ndarray (3,)
        Angular rate of the base (rad/s) and its rate of change in the last step (rad/s²), FRD.
    specific_force_B : ndarray (3,)
        What an ideal accelerometer at the base's centre of mass reads, ``R^T (a_W - g n)``, FRD, m/s².
    joint_pos, joint_vel, joint_ref : ndarray (k,)
        Arm joint angles (rad), rates (rad/s) and the PID's reference angles (rad); k = 0 without an arm.
    joint_torque : ndarray (k,)
        Joint torques the PID applied in the last step (after the torque limits), N·m.
    rotor_thrust_N : ndarray (N,)
        Thrust each rotor applied in the last step (after lag and limits), N, the vehicle's rotor order.
    thrust_N : float
        Collective thrust ``T`` applied, N.
    torque_B : ndarray (3,)
        Rotor torque applied about the base's centre of mass, FRD, N·m.
    delta_v_W : ndarray (3,)
        Ground-truth translational coupling, NED, m/s².
    delta_w_B : ndarray (3,)
        Ground-truth rotational coupling, FRD, rad/s².
    ee_pos_rel_B, ee_vel_rel_B, ee_acc_rel_B : ndarray (3,)
        End-effector position (m), velocity (m/s) and acceleration (m/s², the velocity's exact
        rate, from MuJoCo's ``qacc`` and ``mj_jacDot``) relative to the base's centre of mass, in
        the base frame (derivatives taken in that frame), FRD. NaN without an arm.
    ee_angvel_rel_B : ndarray (3,)
        Angular velocity of the end effector relative to the base, FRD, rad/s.
    """

    t: float
    p_W: np.ndarray
    v_W: np.ndarray
    a_W: np.ndarray
    q_WB: np.ndarray
    omega_B: np.ndarray
    omega_dot_B: np.ndarray
    specific_force_B: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_ref: np.ndarray
    joint_torque: np.ndarray
    rotor_thrust_N: np.ndarray
    thrust_N: float
    torque_B: np.ndarray
    delta_v_W: np.ndarray
    delta_w_B: np.ndarray
    ee_pos_rel_B: np.ndarray
    ee_vel_rel_B: np.ndarray
    ee_acc_rel_B: np.ndarray
    ee_angvel_rel_B: np.ndarray


def _rotor_sites(m: mujoco.MjModel) -> list[int]:
    """The rotor sites ``rotor1`` .. ``rotorN`` of a built model, in rotor order."""
    ids = []
    while (i := mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"rotor{len(ids) + 1}")) >= 0:
        ids.append(i)
    return ids


def _aero_setup(m: mujoco.MjModel, eff) -> dict | None:
    """What :meth:`Plant._apply_aero` needs, or None when rotor drag, frame drag and downwash are all off.

    * rotor drag: ``(k_d, k_z, lever)`` and the rotors' positions relative to the base's centre of
      mass (base frame, FLU);
    * frame drag: per body (the base, the arm's bodies, the payloads) ``1/2 rho C_d A`` with ``A``
      the mean face area of the body's equivalent inertia box (MuJoCo's box: half sizes
      ``r_i = sqrt(3 (I_j + I_k - I_i) / (2 m))``); force ``-1/2 rho C_d A |v| v`` at its centre of mass;
    * downwash: :func:`_downwash_points`.

    Tilted rotors: their drag and wake are modelled as an upright rotor's at the same place (the
    tilt's share of them is neglected; the thrust itself follows the tilted axis).
    """
    on = {e: eff.on(e) for e in ("rotor_drag", "frame_drag", "downwash")}
    if not any(on.values()):
        return None
    base = m.body("base").id
    rotors = [tuple(float(x) for x in m.site_pos[i]) for i in _rotor_sites(m)]
    pts, dw_bodies, qcoef = _downwash_points(m, eff.get("downwash_cd")) if on["downwash"] else ([], [], 0.0)
    frame = []
    if on["frame_drag"]:
        c0 = 0.5 * AIR_DENSITY * eff.get("frame_drag_cd")
        for b in _vehicle_and_payload_bodies(m):
            mass, I = float(m.body_mass[b]), m.body_inertia[b]
            r = [math.sqrt(max(3.0 * (I[(i + 1) % 3] + I[(i + 2) % 3] - I[i]) / (2.0 * mass), 0.0)) for i in range(3)]
            area = 4.0 * (r[1] * r[2] + r[0] * r[2] + r[0] * r[1]) / 3.0
            frame.append((b, c0 * area))
    bodies = ([base] if on["rotor_drag"] else []) + [b for b, _ in frame]
    bodies += [b for b in dw_bodies if b not in bodies]
    ipos = m.body_ipos[base]
    return {"rotor_drag": ((eff.get("rotor_drag_kd"), eff.get("rotor_drag_kz"), eff.get("flapping_lever_m"))
                           if on["rotor_drag"] else None),
            "rotors": rotors, "rotors_com": [tuple(float(r[k] - ipos[k]) for k in range(3)) for r in rotors],
            "frame": frame, "dw_points": pts, "dw_qcoef": qcoef, "bodies": list(dict.fromkeys(bodies))}


def _vehicle_and_payload_bodies(m: mujoco.MjModel) -> list[int]:
    """The base, every body under it (arm, gripper) and the payloads ("shaker", "staff")."""
    base = m.body("base").id
    return [b for b in range(1, m.nbody)
            if int(m.body_rootid[b]) == int(m.body_rootid[base]) or m.body(b).name in ("shaker", "staff")]


def _downwash_points(m: mujoco.MjModel, cd: float):
    """Where the rotors' wake can push: every geom of the arm (its links and gripper, not the base
    frame, whose blockage is in the measured thrust) and of the payloads, as 3 points along the
    geom's longest axis, each with a third of its side-on area (capsule: length x diameter; box:
    its two longest edges; cylinder: height x diameter). Returns ``(points, bodies, 1/2 rho C_d)``;
    points are ``(body, geom, offset (3, geom frame), area)``."""
    base = m.body("base").id
    names = {"shaker", "staff"}
    bodies, pts = [], []
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        root_ok = b != base and (int(m.body_rootid[b]) == int(m.body_rootid[base]) or m.body(b).name in names)
        if not root_ok:
            continue
        size, kind = m.geom_size[g], int(m.geom_type[g])
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE or kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            half, area, axis = float(size[1]), 4.0 * float(size[0]) * float(size[1]), 2
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            axis = int(np.argmax(size))
            half = float(size[axis])
            area = 4.0 * float(np.sort(size)[-1] * np.sort(size)[-2])
        else:
            continue
        for s in (-2.0 / 3.0, 0.0, 2.0 / 3.0):
            off = [0.0, 0.0, 0.0]
            off[axis] = s * half
            pts.append((b, g, off[0], off[1], off[2], area / 3.0))
        if b not in bodies:
            bodies.append(b)
    return pts, bodies, 0.5 * AIR_DENSITY * float(cd)


def _as_slice(idx: np.ndarray):
    """A slice equal to a run of consecutive indices, else the index array unchanged."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


def _yaw_quat_ned(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class Plant:
    """The aerial manipulator in MuJoCo.

    Parameters
    ----------
    vehicle : str
        Parameter table ``pregme/models/vehicle_<vehicle>.toml``, with optional variants and
        model-error settings after colons (``"paper:arm-mass=1.2"``, :mod:`pregme.sim.model_error`):
        the model is built with the error, :attr:`vehicle_info` without it.
    payload : {None, "shaker", "staff"}
        Object that can be carried. At :meth:`reset` it starts held in the gripper unless
        ``payload_attached=False``.
    scene : {"default", "cart"}
        ``"cart"`` adds the 14.6 kg cart on the floor.
    physics_dt : float
        Physics step, s, in [1e-5, 0.005].

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The MuJoCo model and state (MuJoCo's z-up frames).
    vehicle_info : VehicleInfo
        Nominal numbers for controllers, read from the model (base, arm and gripper; no payload);
        with a model error, from the model of the nominal vehicle instead.
    model_error : ModelError
        How this plant differs from what :attr:`vehicle_info` says (nominal: no difference).
    joint_names : tuple of str
        The k arm joints (none without an arm), in the order of every joint array here.
    n_rotors, n_joints : int
        N rotors (in the vehicle's rotor order, every rotor array here) and k arm joints.
    has_arm : bool
        Whether the vehicle has an arm (k > 0; then also a gripper with its ``ee`` and ``grasp`` sites).
    params : dict
        The vehicle's parameter table (``pregme/models/vehicle_<vehicle>.toml``).
    """

    def __init__(self, *, vehicle: str = "paper", payload: str | None = None,
                 scene: str = "default", physics_dt: float = 0.001, effects=None):
        self.params = mb.load_parameters(vehicle)  # this plant's own copy (build_xml only reads it)
        nominal_vehicle, self.model_error = split_model_error(vehicle)
        self.effects = load_plant(effects)
        xml, assets = mb.build_xml(vehicle, scene=scene, payload=payload, physics_dt=physics_dt,
                                   params=self.params)
        self.vehicle = vehicle
        self.payload = payload
        self.scene = scene
        self.physics_dt = float(physics_dt)
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        m = self.model

        rot = self.params["rotors"]
        self.n_rotors = n_rot = len(rot["motor_components"])
        self._rotor_act = np.array([m.actuator(f"thrust{i}").id for i in range(1, n_rot + 1)])
        # Per rotor (N,), read back from the built model: spin and drag-torque coefficient from the
        # actuator's gear (-spin κ), limits from its ctrlrange, the spin-up time constant from its lag.
        gear_tz = m.actuator_gear[self._rotor_act, 5]
        self._spin = -np.sign(gear_tz)
        self._kappa = np.abs(gear_tz)
        self._thrust_lo = m.actuator_ctrlrange[self._rotor_act, 0].copy()
        self._thrust_hi = m.actuator_ctrlrange[self._rotor_act, 1].copy()
        self._tau_motor = m.actuator_dynprm[self._rotor_act, 0].copy()
        # Optional slower spin-down (the q940 motors: 12.5 ms up, 25 ms down); same as up if absent.
        self._tau_motor_down = mb.rotor_values(rot, "motor_time_constant_down_s", default="motor_time_constant_s")
        if not all(math.isfinite(t) and t > 0.0 for t in self._tau_motor_down):
            raise ConfigError(f"rotors.motor_time_constant_down_s={rot['motor_time_constant_down_s']!r} must be > 0 s")
        self._lag_asymmetric = bool(np.any(self._tau_motor_down != self._tau_motor))
        # Optional ESC curve for normalised-command controllers (VehicleInfo.esc_omega_min_ratio).
        esc = rot.get("esc_omega_min_ratio")
        if esc is not None and not (isinstance(esc, (int, float)) and not isinstance(esc, bool)
                                    and 0.0 <= float(esc) < 1.0):
            raise ConfigError(f"rotors.esc_omega_min_ratio={esc!r} must be a number in [0, 1)")
        self._esc_ratio = None if esc is None else float(esc)
        self._g = float(self.params["scene"]["gravity_mps2"])

        self._base = m.body("base").id
        self.has_arm = mb.has_arm(self.params)
        self._gripper = m.body("gripper").id if self.has_arm else None
        self.joint_names = tuple(link["joint"] for link in self.params["arm"]["links"]) if self.has_arm else ()
        self.n_joints = k = len(self.joint_names)
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in self.joint_names])
        self._dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in self.joint_names])
        self._jrange = np.array([m.jnt_range[m.joint(n).id] for n in self.joint_names]).reshape(k, 2)
        self._jrange_lo, self._jrange_hi = self._jrange[:, 0].copy(), self._jrange[:, 1].copy()
        self._joint_act = np.array([m.actuator(f"tau_{n}").id for n in self.joint_names], dtype=int)
        self._ff_act = np.array([m.actuator(f"ff_{n}").id for n in self.joint_names], dtype=int)
        self._qadr, self._dadr = self._qadr.astype(int), self._dadr.astype(int)
        # The builder lays these out contiguously: index with slices (much cheaper).
        self._qadr, self._dadr, self._rotor_act, self._joint_act, self._ff_act = (
            _as_slice(a) for a in (self._qadr, self._dadr, self._rotor_act, self._joint_act, self._ff_act))
        self._tau_lim = np.asarray(self.params["arm"]["drive"]["torque_limit_Nm"] if k else [], dtype=float)
        pid = self.params["arm_pid"] if k else {key: [] for key in ("kp", "ki", "kd", "integral_limit_Nm")}
        self._kp, self._ki, self._kd = (np.asarray(pid[key], dtype=float) for key in ("kp", "ki", "kd"))
        self._int_lim = np.asarray(pid["integral_limit_Nm"], dtype=float) / np.maximum(self._ki, 1e-12)
        # The motor lag and the joint PID run inside MuJoCo (model_builder._add_actuators). Views
        # into MuJoCo's arrays: rotor thrust (activation, N) and command (ctrl, N), the PID's
        # integral state (activation, rad·s; joints with ki = 0 have none).
        d = self.data
        act_adr = m.actuator_actadr
        self._thrust = d.act[_as_slice(act_adr[self._rotor_act])]
        self._thrust_cmd = d.ctrl[self._rotor_act]
        self._rotor_tau = m.actuator_dynprm[self._rotor_act, 0]  # the lag's time constants (view)
        self._int_joints = np.flatnonzero(act_adr[self._joint_act] >= 0)
        self._int_adr = act_adr[self._joint_act][self._int_joints]
        self._stepped = False  # a step has been taken since reset (else the accelerations are zero)
        self._ee_site = m.site("ee").id if self.has_arm else None
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._ee_body = int(m.site_bodyid[self._ee_site]) if self.has_arm else None
        self._jacp_dot = np.zeros((3, m.nv))
        self._tmp3 = np.zeros(3)  # scratch for mju_cross
        self._grav_mj = m.opt.gravity

        # Objects that can be grasped: name -> (weld id, body id, grasp site id).
        self._objects: dict[str, tuple[int, int, int]] = {}
        for name, body in (("shaker", "shaker"), ("staff", "staff"), ("cart", "cart_handle")):
            eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"grasp_{name}")
            if eq >= 0:
                self._objects[name] = (eq, m.body(body).id, m.site(f"{name}_grasp").id)
        self._hold_eq = m.equality("hold_base").id

        if self.model_error.is_nominal:
            self.vehicle_info = self._make_vehicle_info(m, self.params)
        else:  # what the controllers are told: the vehicle without the error
            nominal_params = mb.load_parameters(nominal_vehicle)
            nominal_model = mujoco.MjModel.from_xml_string(*mb.build_xml(
                nominal_vehicle, scene=scene, payload=payload, physics_dt=physics_dt, params=nominal_params))
            self.vehicle_info = self._make_vehicle_info(nominal_model, nominal_params)
        self._I = self.vehicle_info.inertia_base_B
        self._I_inv = np.linalg.inv(self._I)
        self._rotor_pos_B = self.vehicle_info.rotor_pos_B
        # Each rotor's thrust axis, FRD (N, 3): -n upright; tilted, the built model's site z axis.
        self._rotor_axis_B = self._rotor_axes_frd(m)
        # Rotor torque is linear in the thrusts: tau_B = A f, column i = r_i × (-n) + spin_i κ_i n.
        self._torque_map = self._rotor_torque_map(self._kappa)
        # Thrust along -z_B of all rotors per unit thrust each: N upright (the hover thrust is weight / this).
        self._axis_z_sum = float(self.n_rotors) if self._rotor_axis_B is None else float(-self._rotor_axis_B[:, 2].sum())
        self._axis_down = None if self._rotor_axis_B is None else (-self._rotor_axis_B[:, 2]).tolist()
        self._setup_effects(m)
        self.reset(p_W=np.array([0.0, 0.0, -1.5]))

    @staticmethod
    def _rotor_axes_frd(m: mujoco.MjModel) -> np.ndarray | None:
        """Each rotor site's z axis (its thrust direction) in the base frame, FRD, (N, 3); None when
        every one is the base's +z (FLU), i.e. -n: upright rotors."""
        axes = []
        for i in _rotor_sites(m):
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, m.site_quat[i])
            axes.append(R.reshape(3, 3)[:, 2])
        axes = np.array(axes)
        if np.array_equal(axes, np.tile([0.0, 0.0, 1.0], (len(axes), 1))):
            return None
        return axes * _FLIP_MJ

    def _rotor_torque_map(self, kappa: np.ndarray) -> np.ndarray:
        """``A`` (3, N) with ``tau_B = A f``, FRD, about the base's centre of mass: column i is
        ``r_i × (-n) + spin_i κ_i n`` upright, ``r_i × a_i - spin_i κ_i a_i`` along a tilted axis ``a_i``."""
        if self._rotor_axis_B is None:
            return np.stack([np.cross(r, -_N) + s * k * _N
                             for r, s, k in zip(self._rotor_pos_B, self._spin, kappa)], axis=1)
        return np.stack([np.cross(r, a) - s * k * a
                         for r, a, s, k in zip(self._rotor_pos_B, self._rotor_axis_B, self._spin, kappa)], axis=1)

    # ------------------------------------------------------------------------------------------
    # Effects of a plant profile (pregme.scenarios.plant_effects; all off for "ideal")

    def _setup_effects(self, m: mujoco.MjModel) -> None:
        """The profile's plant-side effects that need no per-trial draw (the rest: :meth:`draw_trial`)."""
        eff = self.effects
        n = self.n_rotors
        self._tau_up = self._tau_motor.copy()      # per rotor (spread: draw_trial)
        self._tau_down = self._tau_motor_down.copy()
        # Command path (set_rotor_commands and cpp/sim/trial.hpp command()): thrust curve, battery,
        # the aerodynamic forces. Off ("ideal"): the command path is as it always was.
        self._cmd_effects = eff.on("thrust_curve") or eff.on("battery") or eff.on("rotor_spread")
        self._gain0 = np.ones(n)                    # thrust coefficient of each rotor / nominal
        self._gain = np.ones(n)                     # ... times the battery's factor now
        self._battery0 = 0.0                        # thrust fraction lost at take-off (drawn)
        self._sag_per_s = eff.get("battery_sag_per_min") / 60.0
        self._curve = eff.get("thrust_curve_error")
        self._thrust_hover_nominal = self.vehicle_info.mass_total_kg * self._g / self._axis_z_sum
        self._gain_adr = self._rotor_act  # actuator_gainprm rows of the rotors
        self._aero = _aero_setup(m, eff)
        if self._aero is not None:
            self._cmd_effects = True
            self._vel6 = np.zeros(6)
        # Arm servos: first-order lag (per arm reference, SERVO_UPDATE_S apart) and backlash.
        self._servo = eff.on("servos")
        lag = eff.get("servo_lag_s")
        self._servo_a = 1.0 - math.exp(-SERVO_UPDATE_S / lag) if lag > 0.0 else 1.0
        self._servo_half = 0.5 * eff.get("servo_backlash_rad")

    def draw_trial(self, rng: np.random.Generator) -> None:
        """This trial's rotors and battery (spread of the coefficients and time constants, state of
        charge), drawn from the trial's own stream; call once, before the first :meth:`reset` flown
        (the runner does). Nothing is drawn for the effects that are off."""
        eff = self.effects
        m = self.model
        if eff.on("rotor_spread"):
            n = rng.standard_normal((3, self.n_rotors))
            self._gain0 = np.maximum(1.0 + eff.get("rotor_thrust_spread") * n[0], 0.5)
            kappa = self._kappa * np.maximum(1.0 + eff.get("rotor_torque_spread") * n[1], 0.5)
            tau_f = np.maximum(1.0 + eff.get("motor_tau_spread") * n[2], 0.3)
            self._tau_up = self._tau_motor * tau_f
            self._tau_down = self._tau_motor_down * tau_f
            self._rotor_tau[:] = self._tau_up
            for i, act in enumerate(np.arange(m.nu)[self._rotor_act]):
                m.actuator_gear[act, 5] = -self._spin[i] * kappa[i]  # as model_builder: -spin κ
            # FRD torque of the applied thrusts with each rotor's own drag-torque coefficient
            self._torque_map = self._rotor_torque_map(kappa)
        if eff.on("battery"):
            self._battery0 = float(rng.uniform(0.0, eff.get("battery_start_deficit")))
        self._apply_gain(0.0)

    def _apply_gain(self, t: float) -> None:
        """Each rotor's thrust per command at time t: its coefficient times the battery's factor."""
        self._gain = self._gain0 * (1.0 - self._battery0 - self._sag_per_s * t)
        self.model.actuator_gainprm[self._gain_adr, 0] = self._gain

    def rotor_hz(self) -> np.ndarray:
        """Each rotor's rotation frequency at hover with what it carries now, Hz (for the vibration)."""
        hover = float(np.sum(self._thrust)) / self.n_rotors
        return np.sqrt(hover / (self._gain0 * ROTOR_THRUST_COEFF)) / (2.0 * math.pi)

    # ------------------------------------------------------------------------------------------
    # Nominal numbers

    def _make_vehicle_info(self, m: mujoco.MjModel, params: dict) -> VehicleInfo:
        """The nominal numbers of model ``m`` built from table ``params`` (the plant's own, or the
        nominal vehicle's under a model error: same bodies, joints and sites by name).

        Everything comes from the compiled model: masses and inertias of its bodies, rotor positions
        and thrust axes from the rotor sites, spin, drag-torque coefficient, limits and time constant
        from the thrust actuators (rotors that differ: the largest minimum, the smallest maximum,
        the mean κ and τ; the controllers model identical rotors), the arm from its bodies and joints.
        ``params`` only gives what the model does not hold (the ESC curve)."""
        base = m.body("base").id
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        # Base inertia in the base frame (MuJoCo stores principal values and axes).
        Rp = np.zeros(9)
        mujoco.mju_quat2Mat(Rp, m.body_iquat[base])
        Rp = Rp.reshape(3, 3)
        I_flu = Rp @ np.diag(m.body_inertia[base]) @ Rp.T
        I_frd = frames.rot_mj_to_ned(I_flu)  # C I C: same transformation as a rotation matrix
        sites = _rotor_sites(m)
        rotor_pos = np.array([frames.vec_mj_to_ned(m.site_pos[i]) for i in sites])
        act = np.array([m.actuator(f"thrust{i}").id for i in range(1, len(sites) + 1)])
        gear_tz = m.actuator_gear[act, 5]

        def one(values: np.ndarray) -> float:  # identical rotors: their value exactly; else the mean
            return float(values[0]) if np.all(values == values[0]) else float(np.mean(values))

        # Base, arm and gripper: everything under the base body (payloads and cart are separate bodies).
        mass_total = float(m.body_subtreemass[base])
        return VehicleInfo(
            mass_total_kg=mass_total,
            mass_base_kg=float(m.body_mass[base]),
            inertia_base_B=I_frd,
            rotor_pos_B=rotor_pos,
            rotor_spin=-np.sign(gear_tz),
            yaw_moment_coeff_m=one(np.abs(gear_tz)),
            thrust_min_N=float(np.max(m.actuator_ctrlrange[act, 0])),
            thrust_max_N=float(np.min(m.actuator_ctrlrange[act, 1])),
            motor_time_constant_s=one(m.actuator_dynprm[act, 0]),
            gravity_mps2=float(-m.opt.gravity[2]),
            arm_joint_names=self.joint_names,
            arm=self._make_arm_info(m) if self.has_arm else None,
            weight_N=self._weight_N(m),
            esc_omega_min_ratio=self._esc_ratio,
            rotor_axis_B=self._rotor_axes_frd(m),
        )

    def _weight_N(self, m: mujoco.MjModel) -> float | None:
        """Gravity on the base's subtree of ``m``, N, if some of it is gravity-compensated (else None)."""
        base = m.body("base").id
        bodies = [b for b in range(m.nbody) if b == base or self._in_subtree(m, b, base)]
        if not np.any(m.body_gravcomp[bodies] != 0.0):
            return None
        return float(np.sum(m.body_mass[bodies] * (1.0 - m.body_gravcomp[bodies])) * self._g)

    @staticmethod
    def _in_subtree(m: mujoco.MjModel, b: int, root: int) -> bool:
        while b > 0:
            if b == root:
                return True
            b = int(m.body_parentid[b])
        return False

    def _make_arm_info(self, m: mujoco.MjModel) -> ArmInfo:
        """The arm's kinematic chain and masses as compiled into ``m`` (no payload)."""

        def rot(quat) -> np.ndarray:
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, quat)
            return R.reshape(3, 3)

        mount = m.body("arm_base")
        # The base body's frame is at its centre of mass (builder); FLU -> FRD is diag(1, -1, -1).
        C = np.diag([1.0, -1.0, -1.0])
        links = []
        for name in self.joint_names:
            j = m.joint(name)
            b = m.jnt_bodyid[j.id]
            links.append(ArmLinkInfo(joint=name, origin_pos=m.body_pos[b].copy(), origin_R=rot(m.body_quat[b]),
                                     axis=m.jnt_axis[j.id].copy(), mass_kg=float(m.body_mass[b]),
                                     com=m.body_ipos[b].copy()))
        g = m.body("gripper")
        tool_com = m.body_pos[g.id] + rot(m.body_quat[g.id]) @ m.body_ipos[g.id]
        return ArmInfo(mount_pos_B=C @ m.body_pos[mount.id], mount_R_B=C @ rot(m.body_quat[mount.id]),
                       base_mass_kg=float(m.body_mass[mount.id]), base_com=m.body_ipos[mount.id].copy(),
                       links=tuple(links), tool_mass_kg=float(m.body_mass[g.id]), tool_com=tool_com)

    # ------------------------------------------------------------------------------------------
    # Commands

    def reset(self, *, p_W, yaw: float = 0.0, joint_pos=None, payload_attached: bool = True) -> None:
        """Put the vehicle at rest at ``p_W`` (NED, m) with heading ``yaw`` (rad), rotors at hover thrust.

        Parameters
        ----------
        p_W : array_like (3,)
            Position of the base's centre of mass, NED, m.
        yaw : float
            Heading, rad (level attitude).
        joint_pos : array_like (k,), optional
            Arm joint angles, rad (default: all zero, the arm hanging straight down).
            The PID reference is set to them and its integral to the static joint torques, so
            the arm starts at rest instead of sagging.
        payload_attached : bool
            If the plant has a payload, start with it held in the gripper (else it is left where
            the model puts it; use :meth:`place_object`).
        """
        p_W = self._vec(p_W, 3, "p_W")
        if not math.isfinite(yaw):
            raise ConfigError(f"yaw={yaw!r} rad must be finite")
        k = self.n_joints
        q_arm = np.zeros(k) if joint_pos is None else self._joint_vec(joint_pos, "joint_pos")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[0:3] = frames.vec_ned_to_mj(p_W)
        d.qpos[3:7] = frames.quat_ned_to_mj(_yaw_quat_ned(yaw))
        d.qpos[self._qadr] = q_arm
        d.eq_active[:] = 0
        mujoco.mj_forward(m, d)
        carried = self.vehicle_info.mass_total_kg
        if self.payload is not None and payload_attached:
            self._place_in_gripper(self.payload)
            self.attach(self.payload)
            carried += float(m.body_subtreemass[self._objects[self.payload][1]])
        self._attached: str | None = self._attached_name()
        hover = carried * self._g / self._axis_z_sum
        self._thrust[:] = hover
        self._thrust_cmd[:] = hover
        self._q_ref = q_arm.copy()
        self._qd_ref = np.zeros(k)
        self._servo_q, self._servo_qd, self._servo_out = q_arm.copy(), np.zeros(k), q_arm.copy()
        self._aero_t = -math.inf  # when the aerodynamic forces were last computed
        d.ctrl[self._joint_act] = q_arm
        d.ctrl[self._ff_act] = 0.0
        # At rest means the arm already holds its pose: the PID's integral starts at the static
        # joint torques (gravity of the outboard links, MuJoCo's bias force at zero velocity).
        mujoco.mj_forward(m, d)
        static = d.qfrc_bias[self._dadr].copy()
        if self._attached in ("shaker", "staff"):  # plus the held payload's weight at its CoM
            body = self._objects[self._attached][1]
            jacp = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jacp, None, d.xipos[body], self._gripper)
            static += jacp[:, self._dadr].T @ (-m.body_mass[body] * m.opt.gravity)
        integral = np.clip(static / np.maximum(self._ki, 1e-12), -self._int_lim, self._int_lim)
        d.act[self._int_adr] = integral[self._int_joints]
        self._stepped = False
        self._truth: TruthState | None = None

    def set_rotor_commands(self, thrust_cmd_N) -> None:
        """Commanded thrust per rotor, N, PX4 order; clipped to the limits; the motors lag behind in :meth:`step`."""
        cmd = np.asarray(thrust_cmd_N, dtype=float)
        if cmd.shape != (self.n_rotors,) or not np.isfinite(cmd).all():
            raise ValueError(f"thrust_cmd_N={cmd!r} must be {self.n_rotors} finite values in N, shape "
                             f"({self.n_rotors},), one per rotor")
        np.minimum(np.maximum(cmd, self._thrust_lo), self._thrust_hi, out=self._thrust_cmd)
        if self._cmd_effects:
            self._effects_command()
        if self._lag_asymmetric:
            # Spin-up and spin-down lag differ. While a command is held the thrust approaches it
            # without crossing it, so the side it starts on picks the time constant for the whole hold.
            self._rotor_tau[:] = np.where(self._thrust_cmd >= self._thrust, self._tau_up, self._tau_down)

    def _effects_command(self) -> None:
        """The profile's command path, per rotor on Python floats (cpp/sim/trial.hpp command() does
        the same operations in the same order): the plant's thrust curve against the controller's,
        the battery's factor now, and the aerodynamic forces (:meth:`_apply_aero`)."""
        d = self.data
        t = d.time
        if self._curve != 0.0:
            c, th, lo, hi = self._curve, self._thrust_hover_nominal, self._thrust_lo, self._thrust_hi
            u = self._thrust_cmd
            for i in range(self.n_rotors):
                ui = float(u[i])
                u[i] = min(max(ui * (1.0 + c * (ui / th - 1.0)), float(lo[i])), float(hi[i]))
        g0 = self._gain0
        f = 1.0 - self._battery0 - self._sag_per_s * t
        gain = self._gain
        for i in range(self.n_rotors):
            gain[i] = float(g0[i]) * f
        self.model.actuator_gainprm[self._gain_adr, 0] = gain
        if self._aero is not None and t - self._aero_t >= AERO_PERIOD_S - 1e-9:  # at most at 250 Hz
            self._aero_t = t
            self._apply_aero()

    def set_arm_reference(self, q_ref, qd_ref=None) -> None:
        """Joint angle references (rad, inside the joint ranges) and optional rate references (rad/s)."""
        q = np.array(q_ref, dtype=float)
        k = self.n_joints
        # In range (which NaN never is) and finite rates: the cheap test; else the full one raises.
        if q.shape != (k,) or not ((q >= self._jrange_lo).all() and (q <= self._jrange_hi).all()):
            q = self._joint_vec(q_ref, "q_ref")
        if qd_ref is None:
            qd = np.zeros(k)
        else:
            qd = np.array(qd_ref, dtype=float)
            if qd.shape != (k,) or not np.isfinite(qd).all():
                qd = self._vec(qd_ref, k, "qd_ref")
        self._q_ref = q
        self._qd_ref = qd
        d = self.data
        if self._servo:  # the joint drives' lag and backlash (cpp/sim/trial.hpp setArmReference)
            q, qd = self._servo_reference(q, qd)
        d.ctrl[self._joint_act] = q
        d.ctrl[self._ff_act] = self._kd * qd  # the PID's kd (qd_ref - qd) = kd qd_ref + MuJoCo's kd (-qd)

    def _apply_aero(self) -> None:
        """Rotor drag with its flapping lever, frame drag and the downwash (:func:`_aero_setup`), as
        ``xfrc_applied`` (world frame, at each body's centre of mass), recomputed at the first command
        at least AERO_PERIOD_S after the last (250 Hz; the forces change on the scale of the flight,
        not of a 1 ms step) and held in between. Velocities are
        the state's now, poses MuJoCo's of the last step's start. Python floats, written out as
        cpp/sim/trial.hpp aero() does it."""
        d, m = self.data, self.model
        ax = self._aero
        R = d.xmat[self._base].tolist()
        thrust, gain, g0 = self._thrust, self._gain, self._gain0
        n_rot = self.n_rotors
        T = [float(thrust[i]) * float(gain[i]) for i in range(n_rot)]  # applied now
        acc = {b: [0.0] * 6 for b in ax["bodies"]}
        if ax["rotor_drag"] is not None:
            kd, kz, lever = ax["rotor_drag"]
            v = d.qvel[0:3].tolist()
            w = d.qvel[3:6].tolist()  # body frame
            vb = [R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2] for i in range(3)]
            F = [0.0, 0.0, 0.0]
            tau = [0.0, 0.0, 0.0]
            for i in range(n_rot):
                rx, ry, rz = ax["rotors_com"][i]
                pz = rz + lever  # the in-plane force acts this far up: the flapping moment
                om = math.sqrt(max(T[i], 0.0) / (float(g0[i]) * ROTOR_THRUST_COEFF))
                ux = vb[0] + (w[1] * pz - w[2] * ry)
                uy = vb[1] + (w[2] * rx - w[0] * pz)
                uz = vb[2] + (w[0] * ry - w[1] * rx)
                fx, fy, fz = -kd * om * ux, -kd * om * uy, -kz * om * uz
                F[0] += fx
                F[1] += fy
                F[2] += fz
                tau[0] += ry * fz - pz * fy
                tau[1] += pz * fx - rx * fz
                tau[2] += rx * fy - ry * fx
            out = acc[self._base]
            for i in range(3):
                out[i] += R[3 * i] * F[0] + R[3 * i + 1] * F[1] + R[3 * i + 2] * F[2]
                out[3 + i] += R[3 * i] * tau[0] + R[3 * i + 1] * tau[1] + R[3 * i + 2] * tau[2]
        if ax["frame"]:
            res = self._vel6
            for b, c in ax["frame"]:
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, res, 0)
                vx, vy, vz = float(res[3]), float(res[4]), float(res[5])
                sp = math.sqrt(vx * vx + vy * vy + vz * vz)
                out = acc[b]
                out[0] += -c * sp * vx
                out[1] += -c * sp * vy
                out[2] += -c * sp * vz
        x0 = d.xpos[self._base].tolist()
        rotors = ax["rotors"]
        qcoef = ax["dw_qcoef"]
        vh = [math.sqrt(max(T[i], 0.0) * _VH_FACTOR) for i in range(n_rot)]
        for b, g, o0, o1, o2, area in ax["dw_points"]:
            gm = d.geom_xmat[g].tolist()
            gp = d.geom_xpos[g].tolist()
            p = [gp[i] + gm[3 * i] * o0 + gm[3 * i + 1] * o1 + gm[3 * i + 2] * o2 for i in range(3)]
            dx = [p[0] - x0[0], p[1] - x0[1], p[2] - x0[2]]
            r = [R[i] * dx[0] + R[3 + i] * dx[1] + R[6 + i] * dx[2] for i in range(3)]  # base frame
            total = 0.0
            for i in range(n_rot):
                rx, ry, rz = rotors[i]
                dz = rz - r[2]
                if dz <= 0.0:
                    continue
                hx, hy = r[0] - rx, r[1] - ry
                w = (_WAKE_R + _WAKE_EDGE - math.sqrt(hx * hx + hy * hy)) / (2.0 * _WAKE_EDGE)
                if w <= 0.0:
                    continue
                w = min(w, 1.0)
                v = vh[i] * (1.0 + dz / math.sqrt(dz * dz + _ROTOR_R2))
                total += qcoef * area * v * v * w
            if total == 0.0:
                continue
            f = [-total * R[2], -total * R[5], -total * R[8]]  # along the base's -z (the wake's direction)
            c = d.xipos[b].tolist()
            a = [p[0] - c[0], p[1] - c[1], p[2] - c[2]]
            out = acc[b]
            out[0] += f[0]
            out[1] += f[1]
            out[2] += f[2]
            out[3] += a[1] * f[2] - a[2] * f[1]
            out[4] += a[2] * f[0] - a[0] * f[2]
            out[5] += a[0] * f[1] - a[1] * f[0]
        for b, wrench in acc.items():
            d.xfrc_applied[b] = wrench

    def _servo_reference(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What each joint drive follows: the reference lagged (first order, one update per call)
        and through the backlash (the output moves only when the lagged reference pushes it)."""
        a, b = self._servo_a, self._servo_half
        qf, qdf, qo = self._servo_q, self._servo_qd, self._servo_out
        for j in range(self.n_joints):
            qf[j] = qf[j] + a * (q[j] - qf[j])
            qdf[j] = qdf[j] + a * (qd[j] - qdf[j])
            o = min(max(qo[j], qf[j] - b), qf[j] + b)
            qo[j] = min(max(o, self._jrange_lo[j]), self._jrange_hi[j])
        return qo.copy(), qdf.copy()

    def hold_base(self, hold: bool = True) -> None:
        """Weld the base to the world where it is now (arm-only experiments), or let it go."""
        if hold:
            self._keep_truth()
            self._weld_to_current(self._hold_eq)
        self.data.eq_active[self._hold_eq] = int(hold)

    def attach(self, obj: str) -> None:
        """Grasp ``obj`` in its current relative pose: "shaker" and "staff" rigidly (weld), the cart's
        handle as a ball joint at the grasp point (the bar pivots in the fingers).

        Raises
        ------
        ConfigError
            If the object is not in this scene, or its grasp point is more than 5 cm from the gripper's.
        """
        eq, body, site = self._object(obj)
        self._keep_truth()
        mujoco.mj_kinematics(self.model, self.data)
        gap = float(np.linalg.norm(self.data.site_xpos[site] - self.data.site_xpos[self.model.site("grasp").id]))
        if gap > 0.05:
            raise ConfigError(f"attach({obj!r}): its grasp point is {gap:.3f} m from the gripper; valid: <= 0.05 m")
        self._weld_to_current(eq)
        self.data.eq_active[eq] = 1
        self._attached = obj

    def release(self) -> None:
        """Let go of whatever the gripper holds."""
        for eq, _, _ in self._objects.values():
            self.data.eq_active[eq] = 0
        self._attached = None

    @property
    def attached(self) -> str | None:
        """The object held in the gripper, or None."""
        return self._attached

    def place_object(self, obj: str, p_W, q_WB=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Put a free payload ("shaker", "staff") at rest at ``p_W`` (NED, m) with attitude ``q_WB``."""
        if obj == "cart" or obj not in self._objects:
            raise ConfigError(f"place_object: obj={obj!r} is not a free payload of this plant; "
                              f"valid: {[o for o in self._objects if o != 'cart']}")
        jnt = self.model.joint(f"{obj}_free")
        a, v = self.model.jnt_qposadr[jnt.id], self.model.jnt_dofadr[jnt.id]
        q = self._vec(q_WB, 4, "q_WB")
        self._keep_truth()
        self.data.qpos[a:a + 3] = frames.vec_ned_to_mj(self._vec(p_W, 3, "p_W"))
        self.data.qpos[a + 3:a + 7] = frames.quat_ned_to_mj(q / np.linalg.norm(q))
        self.data.qvel[v:v + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def object_grasp_point_W(self, obj: str) -> np.ndarray:
        """Where ``obj``'s grasp point is now, NED, m (e.g. the cart's handle)."""
        _, _, site = self._object(obj)
        self._keep_truth()
        mujoco.mj_kinematics(self.model, self.data)
        return frames.vec_mj_to_ned(self.data.site_xpos[site].copy())

    def object_poses_W(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World pose of every object of the scene now: ``{name: (p_W, q_WO)}``, read-only.

        ``name`` is the object's name ("shaker", "staff", "cart"), the pose that of its root body
        (for the cart its chassis, the handle rides on it): ``p_W`` (3,) the body frame's origin,
        NED, m; ``q_WO`` (4,) scalar-first, the body frame to NED with the same flip as the base
        (``R_ned = C R_mj C``, :mod:`pregme.sim.frames`). Computed from the state after the last
        step (``qpos``, as :meth:`truth`'s pose; MuJoCo's ``xpos`` still holds the step's start),
        on a scratch ``MjData``, so the simulation's own data are not touched. Empty without objects.
        """
        if not self._objects:
            return {}
        m = self.model
        kin = getattr(self, "_pose_data", None)
        if kin is None:  # created on first use: scenes without objects never pay for it
            kin = self._pose_data = mujoco.MjData(m)
            self._pose_bodies = {name: int(m.body_rootid[body]) for name, (_, body, _) in self._objects.items()}
        kin.qpos[:] = self.data.qpos
        mujoco.mj_kinematics(m, kin)
        return {name: (kin.xpos[b] * _FLIP_MJ, kin.xquat[b] * _QFLIP_MJ) for name, b in self._pose_bodies.items()}

    def gripper_grasp_point_W(self) -> np.ndarray:
        """Where the gripper holds objects, NED, m."""
        if not self.has_arm:
            raise ConfigError(f"vehicle={self.vehicle!r} has no arm, so no gripper")
        self._keep_truth()
        mujoco.mj_kinematics(self.model, self.data)
        return frames.vec_mj_to_ned(self.data.site_xpos[self.model.site("grasp").id].copy())

    # ------------------------------------------------------------------------------------------
    # Stepping

    def step(self, n: int = 1) -> None:
        """``n`` physics steps (motor lag, joint PID and MuJoCo's step, all inside MuJoCo), commands held.

        The ground truth is computed only when :meth:`truth` (or :meth:`imu_truth`) asks for it,
        from MuJoCo's quantities of the last of the ``n`` steps.
        """
        if n.__class__ is not int or n < 1:  # (the exact-type test is the cheap one; bool is no int here)
            if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1):
                raise ValueError(f"n={n!r} physics steps must be an integer >= 1")
            n = int(n)
        mujoco.mj_step(self.model, self.data, n)
        self._stepped = True
        self._truth = None

    def truth(self) -> TruthState:
        """The true state after the last step (NED/FRD); see the module docstring for timing.

        Right after :meth:`reset` (no step yet) the accelerations are reported as zero.
        """
        if self._truth is None:
            self._truth = self._make_truth()
        return self._truth

    def imu_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What an ideal IMU reads after the last step: ``(q_WB, omega_B, specific_force_B)``.

        The same numbers as :meth:`truth`'s fields of those names, without building the rest.
        """
        if self._truth is not None:
            tr = self._truth
            return tr.q_WB, tr.omega_B, tr.specific_force_B
        d = self.data
        q = d.qpos[3:7] * _QFLIP_MJ
        w = d.qvel[3:6] * _FLIP_MJ
        if not self._stepped:
            return q, w, self._g * _rest_specific_force_per_g(q)
        # R_mj^T (qacc - g_mj) in FLU, then to FRD (R, qacc: the step's start, see the module docstring).
        R = d.xmat[self._base].reshape(3, 3)
        return q, w, (R.T @ (d.qacc[0:3] - self._grav_mj)) * _FLIP_MJ

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint angles (rad) and rates (rad/s) now, copies; as :meth:`truth`'s ``joint_pos, joint_vel``."""
        d = self.data
        return d.qpos[self._qadr].copy(), d.qvel[self._dadr].copy()

    def warnings(self) -> dict[str, int]:
        """MuJoCo's warning counters that are non-zero, by name (empty when all is well)."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out

    # ------------------------------------------------------------------------------------------
    # Internals

    def _integral_state(self) -> np.ndarray:
        """The joint PID's integral of the angle error (rad·s) per joint, from MuJoCo's activations; (k,)."""
        out = np.zeros(self.n_joints)
        out[self._int_joints] = self.data.act[self._int_adr]
        return out

    def _keep_truth(self) -> None:
        """Compute the truth of the last step now, before a MuJoCo call overwrites what it is made of."""
        if self._stepped and self._truth is None:
            self._truth = self._make_truth()

    def _make_truth(self) -> TruthState:
        m, d = self.model, self.data
        b, dadr, flip = self._base, self._dadr, _FLIP_MJ
        # After mj_step, qacc and the kinematics (xpos, xmat, site_xpos, cvel, cdof_dot, ...) are
        # those of the last step's start; the velocities at that start are qvel - dt qacc
        # (semi-implicit Euler, damping explicit). Right after reset: the current state, no
        # acceleration. Computed in MuJoCo's frames (C = diag(1, -1, -1) to NED/FRD, see
        # frames.py), converted at the end: with the base's R (FLU to z-up), a = qacc[0:3] and
        # g_mj = (0, 0, -g), NED's R n = -C R e_z, so
        #   delta_v_W = C (a - g_mj - (T / m) R e_z),   specific_force_B = C R^T (a - g_mj).
        if self._stepped:
            qacc = d.qacc
            qvel_pre = d.qvel - self.physics_dt * qacc
            joint_torque = d.qfrc_actuator[dadr].copy()
        else:
            qacc = np.zeros(m.nv)
            qvel_pre = d.qvel.copy()
            joint_torque = np.zeros(self.n_joints)
        R = d.xmat[b].reshape(3, 3)  # FLU base to z-up world
        RT = R.T
        f = self._thrust * self._gain if self._cmd_effects else self._thrust.copy()  # applied thrust
        # The collective thrust along -z_B (tilted rotors: their axes' share; the rest is in delta_v),
        # summed in rotor order as cpp/sim/trial.hpp does (numpy's pairwise sum differs from 8 terms
        # on, Python's sum() compensates from 3.12 on)
        T = 0.0
        if self._axis_down is None:
            for x in f.tolist():
                T += x
        else:
            for a, x in zip(self._axis_down, f.tolist()):
                T += a * x
        tau = self._torque_map @ f
        a_free = qacc[0:3] - self._grav_mj
        delta_v = (a_free - (T / self.vehicle_info.mass_total_kg) * R[:, 2]) * flip
        omega_pre = qvel_pre[3:6] * flip  # the free joint's angular velocity is in the body frame
        omega_dot = qacc[3:6] * flip
        gyro = self._tmp3
        mujoco.mju_cross(gyro, omega_pre, self._I @ omega_pre)
        delta_w = omega_dot - self._I_inv @ (tau - gyro)
        # End effector relative to the base, base frame: only the arm joints' Jacobian columns
        # enter. v = R^T J_arm qd_arm; its rate along the motion (J_arm's total derivative from
        # mj_jacDot, and the base's rotation of the frame it is expressed in):
        # dv/dt = R^T (J_arm qdd_arm + dJ_arm/dt qd_arm) - omega_B x v.
        if not self.has_arm:
            nan3 = np.full(3, np.nan)
            return TruthState(
                t=float(d.time), p_W=d.qpos[0:3] * flip, v_W=d.qvel[0:3] * flip, a_W=qacc[0:3] * flip,
                q_WB=d.qpos[3:7] * _QFLIP_MJ, omega_B=d.qvel[3:6] * flip, omega_dot_B=omega_dot,
                specific_force_B=(RT @ a_free) * flip, joint_pos=np.zeros(0), joint_vel=np.zeros(0),
                joint_ref=np.zeros(0), joint_torque=joint_torque, rotor_thrust_N=f, thrust_N=T, torque_B=tau,
                delta_v_W=delta_v, delta_w_B=delta_w, ee_pos_rel_B=nan3, ee_vel_rel_B=nan3.copy(),
                ee_acc_rel_B=nan3.copy(), ee_angvel_rel_B=nan3.copy())
        site = d.site_xpos[self._ee_site]
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self._ee_site)
        qd = qvel_pre[dadr]
        Jp = self._jacp[:, dadr]
        ee_v = RT @ (Jp @ qd)
        if self._stepped:
            mujoco.mj_jacDot(m, d, self._jacp_dot, None, site, self._ee_body)
            mujoco.mju_cross(gyro, qvel_pre[3:6], ee_v)
            ee_a = (RT @ (Jp @ qacc[dadr] + self._jacp_dot[:, dadr] @ qd) - gyro) * flip
        else:
            ee_a = np.zeros(3)
        return TruthState(
            t=float(d.time),
            p_W=d.qpos[0:3] * flip,
            v_W=d.qvel[0:3] * flip,
            a_W=qacc[0:3] * flip,
            q_WB=d.qpos[3:7] * _QFLIP_MJ,
            omega_B=d.qvel[3:6] * flip,
            omega_dot_B=omega_dot,
            specific_force_B=(RT @ a_free) * flip,
            joint_pos=d.qpos[self._qadr].copy(),
            joint_vel=d.qvel[dadr].copy(),
            joint_ref=self._q_ref.copy(),
            joint_torque=joint_torque,
            rotor_thrust_N=f,
            thrust_N=T,
            torque_B=tau,
            delta_v_W=delta_v,
            delta_w_B=delta_w,
            ee_pos_rel_B=(RT @ (site - d.xpos[b])) * flip,
            ee_vel_rel_B=ee_v * flip,
            ee_acc_rel_B=ee_a,
            ee_angvel_rel_B=(RT @ (self._jacr[:, dadr] @ qd)) * flip,
        )

    def rotor_torque_B(self, thrust_N) -> np.ndarray:
        """Torque of rotor thrusts about the base's centre of mass, FRD, N·m: ``Σ r_i × (-f_i n) + spin_i κ f_i n``."""
        return self._torque_map @ np.asarray(thrust_N, dtype=float)

    def _attached_name(self) -> str | None:
        for name, (eq, _, _) in self._objects.items():
            if self.data.eq_active[eq]:
                return name
        return None

    def _object(self, obj: str):
        if obj not in self._objects:
            raise ConfigError(f"obj={obj!r} is not in this plant (payload={self.payload!r}, scene={self.scene!r}); "
                              f"valid: {sorted(self._objects)}")
        return self._objects[obj]

    def _place_in_gripper(self, obj: str) -> None:
        """Move a free payload so that its grasp frame coincides with the gripper's grasp site."""
        m, d = self.model, self.data
        _, body, site = self._objects[obj]
        g = m.site("grasp").id
        R_g = d.site_xmat[g].reshape(3, 3)
        # Grasp site pose in the object's frame.
        R_s = np.zeros(9)
        mujoco.mju_quat2Mat(R_s, m.site_quat[site])
        R_s = R_s.reshape(3, 3)
        R_obj = R_g @ R_s.T
        p_obj = d.site_xpos[g] - R_obj @ m.site_pos[site]
        q_obj = np.zeros(4)
        mujoco.mju_mat2Quat(q_obj, R_obj.ravel())
        jnt = m.joint(f"{obj}_free")
        a = m.jnt_qposadr[jnt.id]
        d.qpos[a:a + 3] = p_obj
        d.qpos[a + 3:a + 7] = q_obj
        mujoco.mj_forward(m, d)

    def _weld_to_current(self, eq: int) -> None:
        """Set a weld's (or ball joint's) relative pose to the bodies' current one, so that switching it on moves nothing.

        MuJoCo's weld data: anchor (3, in body2's frame), relpose position (3) and quaternion (4) of
        body2 in body1's frame, torque scale. Connect (ball joint) data: the anchor in body1's frame
        (3) and in body2's frame (3); here body1's anchor (the gripper's grasp point, from the
        MJCF) is kept and body2's is set to the same point now. Body 0 is the world.
        """
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        b1, b2 = int(m.eq_obj1id[eq]), int(m.eq_obj2id[eq])
        p1, R1 = d.xpos[b1], d.xmat[b1].reshape(3, 3)
        p2, R2 = d.xpos[b2], d.xmat[b2].reshape(3, 3)
        if m.eq_type[eq] == mujoco.mjtEq.mjEQ_CONNECT:
            anchor_W = p1 + R1 @ m.eq_data[eq, 0:3]
            m.eq_data[eq, 3:6] = R2.T @ (anchor_W - p2)
            return
        rel_p = R1.T @ (p2 - p1)
        rel_q = np.zeros(4)
        mujoco.mju_mat2Quat(rel_q, (R1.T @ R2).ravel())
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_p
        m.eq_data[eq, 6:10] = rel_q
        m.eq_data[eq, 10] = 1.0

    @staticmethod
    def _vec(x, n: int, name: str) -> np.ndarray:
        v = np.asarray(x, dtype=float)
        if v.shape != (n,) or not np.isfinite(v).all():
            raise ConfigError(f"{name}={x!r} must be {n} finite numbers")
        return v.copy()

    def _joint_vec(self, x, name: str) -> np.ndarray:
        q = self._vec(x, self.n_joints, name)
        lo, hi = self._jrange_lo, self._jrange_hi
        if not ((q >= lo).all() and (q <= hi).all()):
            bad = np.flatnonzero((q < lo) | (q > hi))
            i = int(bad[0])
            raise ConfigError(f"{name}[{i}] ({self.joint_names[i]}) = {q[i]:.4f} rad is out of range; "
                              f"valid: [{lo[i]:.2f}, {hi[i]:.2f}] rad")
        return q
