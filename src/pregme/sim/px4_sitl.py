"""``pregme px4-sim``: our MuJoCo plant as PX4's external simulator, so PX4 itself flies a scenario.

PX4's ``simulator_mavlink`` module (SITL; a Pixhawk in HIL mode over a serial port for HITL)
connects to an external simulator and exchanges HIL messages with it (PX4 user guide,
"Simulation" / "Simulator MAVLink API"; the facts we rely on, with sources:
``shared/reference/px4-simulator-interface.md``). Here we are that simulator:

* a TCP server on port ``4560 + instance`` (PX4 connects, retrying), or a serial port (HITL);
* every sensor step (``sensor_rate_hz``, 250 Hz as PX4 SITL expects with ``IMU_INTEG_RATE 250``)
  we send ``HIL_SENSOR`` (id 0): accelerometer (specific force, m/s², body FRD), gyro (rad/s,
  FRD), magnetometer (gauss, FRD), barometer (hPa, pressure altitude m, °C), with
  ``fields_updated`` = accel | gyro | mag | baro bits (0x1BFF), ``time_usec`` = the simulated time
  in µs (PX4's clock in lockstep), strictly increasing;
* motion capture as EKF2 fuses it: ``ODOMETRY`` with estimator type VISION (a MOCAP one reaches a
  topic EKF2 ignores), position NED and attitude, velocity unknown (NaN), ``time_usec`` the
  capture time; the frames are those of the scenario's motion capture
  (:class:`~pregme.sim.sensors.Mocap`: rate, latency, jitter, noise, drops, outages);
* ``HIL_STATE_QUATERNION`` ground truth at the interval PX4 asks for (``SET_MESSAGE_INTERVAL``);
* PX4 answers every sensor step with ``HIL_ACTUATOR_CONTROLS``; ``controls[0:N]`` (motors, in
  [0, 1], in the vehicle's rotor order: PX4's quad-X order on the shipped vehicles, ``CA_ROTORn``
  of :mod:`pregme.sim.px4_params` on others) go through the vehicle's ESC/thrust curve
  (:func:`~pregme.controllers.base.motor_thrust_N`) to the plant's rotors, whose motor lag acts
  in the physics.

Lockstep (the default): we wait for that answer before the physics goes on (a blocking read
with a timeout, never a busy wait); until PX4's first answer we run paced by the wall clock, as
PX4's boot waits for sensor data. Free-running (``lockstep=False``, and always over a serial
port): the physics is paced by the wall clock and the newest actuator message acts.

A trial flown by PX4: the vehicle starts held on a stand at the scenario's start pose (the
base welded to the world, :meth:`Plant.hold_base`, rotors off); our offboard client
(:mod:`pregme.sim.px4_offboard`) arms PX4, switches it to offboard and streams the setpoint; the
stand lets go when PX4's thrust carries the weight; once the vehicle has stayed within
``settle_band_m`` of the start for ``settle_s``, the trial starts (its t = 0): the reference
trajectory goes to PX4 as the setpoint (position, velocity, acceleration feed-forward), the arm
profiles, payloads, cart and scripted events run as in :func:`~pregme.sim.runner.run_trial`, and
the trial is recorded (same series at ``record_hz``), checked (:func:`~pregme.sim.runner.stop_check`)
and scored (:func:`~pregme.metrics.compute_metrics`) as there. What happened before t = 0 (the
PX4 clock, arming, take-off) is kept in ``pretrial`` (saved as ``pretrial.npz``).
The scenario's faults in flight (:mod:`pregme.sim.faults`) act on the trial's clock, except the
kinds in :data:`UNSUPPORTED_FAULTS`.

Faults end the trial with a named status (:class:`~pregme.sim.runner.ExitStatus`) and keep what
was recorded: ``NO_PEER`` (nobody connected), ``DISCONNECTED``, ``STALLED`` (no actuator message
within ``stall_timeout_s``), ``BAD_MESSAGE`` (a bad checksum or stray bytes on TCP, an actuator
message older than the previous one, a non-finite motor command while armed), ``NOT_ARMED``,
``NO_OFFBOARD``, ``NO_TAKEOFF``. The sockets are closed in every case.
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError
from pregme.metrics import compute_metrics
from pregme.scenarios import Scenario, load_scenario
from pregme.sim import mavlink_frames as mf
from pregme.sim.px4_offboard import PX4_MAIN_MODE_OFFBOARD, OffboardClient
from pregme.sim.runner import (_OBJECT_SERIES, _series_shapes, ARM_REF_PERIOD_S, ExitStatus, TrialResult,
                               _divisor, _first_step_at, floor_and_vehicle_geoms, place_at_start, stop_check, trial_start,
                               apply_due_events)
from pregme.scenarios.faults import IMU_ACCEL_PER_GYRO_SD
from pregme.sim.sensors import Mocap

SIM_PORT_BASE = 4560                 # PX4: simulator_mavlink connects to TCP 4560 + instance
HIL_SENSOR_FIELDS = 0b111 | 0b111000 | 0b111000000 | 0b1101000000000   # accel, gyro, mag, baro: 7167
MAV_MODE_FLAG_SAFETY_ARMED = 128
HIL_STATE_INTERVAL_US = 5000         # PX4 asks for this (SET_MESSAGE_INTERVAL); until then, ours
# The world the sensors read (our own choice: a mocap room with its x axis to magnetic north).
HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0   # PX4 SITL's default home
MAG_FIELD_W_GAUSS = (0.21, 0.0, 0.43)   # NED, no declination (about Zurich's magnitude)
MAG_NOISE_SD_GAUSS = 0.002
BARO_NOISE_SD_M = 0.05
MOCAP_ATT_NOISE_SD_RAD = math.radians(0.1)   # a Vicon room's attitude noise (sub-degree)
# PX4 flags sensor data that never changes as stale; a noiseless sensor setting keeps this much.
IMU_NOISE_FLOOR = (1e-5, 1e-4)       # gyro rad/s, accel m/s²
EARTH_RADIUS_M = 6378137.0
HOME_LAT_E7, HOME_LON_E7 = HOME_LAT_DEG * 1e7, HOME_LON_DEG * 1e7
_DEGE7_PER_M_N = math.degrees(1.0 / EARTH_RADIUS_M) * 1e7
_DEGE7_PER_M_E = math.degrees(1.0 / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG)))) * 1e7
_MG_PER_MPS2 = 1000.0 / 9.80665
_FLIP = np.array([1.0, -1.0, -1.0])        # MuJoCo z-up to NED (pregme.sim.frames)
_QFLIP = np.array([1.0, 1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Px4SimOptions:
    """How ``pregme px4-sim`` serves PX4. Wall-clock timeouts: ``connect_timeout_s``,
    ``stall_timeout_s``; PX4-clock (simulated) ones, from the first sensor step: ``offboard_timeout_s``
    (our client: in offboard by then), ``arm_timeout_s`` (armed by then); ``takeoff_timeout_s`` from
    arming (lifted off the stand and settled at the start by then)."""

    instance: int = 0
    host: str = "127.0.0.1"
    lockstep: bool = True
    serial: str | None = None           # "DEVICE[:BAUD]": HITL over pyserial (free-running)
    sensor_rate_hz: float = 250.0
    offboard: bool = True               # run our offboard client (else someone else flies PX4)
    connect_timeout_s: float = 120.0
    stall_timeout_s: float = 10.0
    first_reply_timeout_s: float = 120.0
    arm_timeout_s: float = 90.0
    offboard_timeout_s: float = 60.0
    takeoff_timeout_s: float = 40.0
    settle_s: float = 2.0
    settle_band_m: float = 0.1
    takeoff_lift_m: float = 0.3         # the first setpoint is this far above the start (take-off)

    _RANGES = {"instance": (0, 999), "sensor_rate_hz": (50.0, 1000.0), "connect_timeout_s": (0.1, 3600.0),
               "stall_timeout_s": (0.01, 600.0), "first_reply_timeout_s": (0.1, 3600.0),
               "arm_timeout_s": (0.1, 3600.0), "offboard_timeout_s": (0.1, 3600.0),
               "takeoff_timeout_s": (0.1, 3600.0), "settle_s": (0.0, 600.0), "settle_band_m": (0.001, 10.0),
               "takeoff_lift_m": (0.0, 5.0)}

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            lo_hi = self._RANGES.get(f.name)
            if lo_hi is None:
                continue
            lo, hi = lo_hi
            ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and lo <= v <= hi
                  and (f.name != "instance" or isinstance(v, int)))
            if not ok:
                raise ConfigError(f"{f.name}={v!r} is out of range; valid: [{lo:g}, {hi:g}]"
                                  + (" (an integer)" if f.name == "instance" else ""))

    @property
    def port(self) -> int:
        return SIM_PORT_BASE + self.instance


# Fault kinds px4-sim does not inject, and why.
UNSUPPORTED_FAULTS = {"imu_dropout": "lockstep needs HIL_SENSOR at every step",
                      "latency_spike": "its mocap wrapper reads trial time, our mocap runs on PX4's clock"}


_ACT_MODE, _ACT_CONTROLS = mf.HIL_ACTUATOR_CONTROLS.index("mode"), mf.HIL_ACTUATOR_CONTROLS.index("controls")
_CMD_COMMAND, _CMD_PARAM1 = mf.COMMAND_LONG.index("command"), mf.COMMAND_LONG.index("param1")


class _NoImu:
    """FaultInjector.install wraps an Imu's ``sample``; px4-sim adds imu_noise itself."""

    def sample(self, *args):
        pass


class LinkFault(Exception):
    """The PX4 link failed; ``status`` is the trial's ExitStatus."""

    def __init__(self, status: ExitStatus, message: str):
        super().__init__(message)
        self.status, self.message = status, message


class TcpLink:
    """The simulator side of PX4's TCP link: listen on ``host:port``, accept PX4, send and receive."""

    strict = True

    def __init__(self, host: str, port: int, connect_timeout_s: float):
        self.conn = None
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.server.bind((host, port))
        except OSError as err:
            self.server.close()
            raise ConfigError(f"--host/--instance: cannot listen on TCP {host}:{port} ({err.strerror}); "
                              "valid: a local address and a free port (another simulator on it?)") from None
        self.server.listen(1)
        self.server.settimeout(connect_timeout_s)
        self.timeout_s = connect_timeout_s
        self.where = f"TCP {host}:{port}"

    def accept(self) -> None:
        try:
            conn, _ = self.server.accept()
        except socket.timeout:
            raise LinkFault(ExitStatus.NO_PEER, f"PX4 did not connect to {self.where} within "
                                                f"{self.timeout_s:g} s") from None
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        self.conn = conn

    def send(self, data: bytes) -> None:
        try:
            self.conn.sendall(data)
        except BlockingIOError:  # the kernel buffer is full: PX4 is not reading; wait for it
            self.conn.setblocking(True)
            self.conn.settimeout(5.0)
            try:
                self.conn.sendall(data)
            except OSError as err:
                raise LinkFault(ExitStatus.DISCONNECTED, f"PX4 stopped reading the link ({err})") from None
            finally:
                self.conn.setblocking(False)
        except OSError as err:
            raise LinkFault(ExitStatus.DISCONNECTED, f"PX4 closed the link ({err.strerror or err})") from None

    def recv(self, timeout_s: float) -> bytes | None:
        """Bytes received within ``timeout_s`` (0: only what is there), None if none."""
        if timeout_s > 0.0:
            ready, _, _ = select.select([self.conn], [], [], timeout_s)
            if not ready:
                return None
        try:
            data = self.conn.recv(65536)
        except BlockingIOError:
            return None
        except OSError as err:
            raise LinkFault(ExitStatus.DISCONNECTED, f"PX4 closed the link ({err.strerror or err})") from None
        if not data:
            raise LinkFault(ExitStatus.DISCONNECTED, "PX4 closed the link")
        return data

    def close(self) -> None:
        for s in (self.conn, self.server):
            if s is not None:
                try:
                    s.close()
                except OSError:
                    pass


class SerialLink:
    """HITL: a Pixhawk in HIL mode on a serial port (pyserial); bytes may be lost, so not strict."""

    strict = False

    def __init__(self, spec: str):
        try:
            import serial
        except ImportError:
            raise ConfigError("serial: HITL needs pyserial (pip install pyserial)") from None
        dev, _, baud = spec.partition(":")
        try:
            rate = int(baud) if baud else 921600
        except ValueError:
            raise ConfigError(f"serial={spec!r}: the baud rate {baud!r} is no integer; valid: DEVICE[:BAUD]") from None
        try:
            self.port = serial.Serial(dev, rate, timeout=0, write_timeout=1.0)
        except (serial.SerialException, ValueError) as err:
            raise ConfigError(f"serial={spec!r}: cannot open it ({err})") from None
        self.where = f"serial {dev} at {rate} baud"

    def accept(self) -> None:
        pass

    def send(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except Exception as err:  # pyserial's SerialException/SerialTimeoutException
            raise LinkFault(ExitStatus.DISCONNECTED, f"the serial port failed ({err})") from None

    def recv(self, timeout_s: float) -> bytes | None:
        try:
            self.port.timeout = timeout_s
            data = self.port.read(max(1, self.port.in_waiting))
        except Exception as err:
            raise LinkFault(ExitStatus.DISCONNECTED, f"the serial port failed ({err})") from None
        return data or None

    def close(self) -> None:
        self.port.close()


def _pressure_hpa(alt_m: float) -> float:
    """ISA pressure at altitude ``alt_m`` (m above mean sea level), hPa."""
    return 1013.25 * (1.0 - 2.25577e-5 * alt_m) ** 5.25588


def _world_to_body(q, v):
    """``R(q)ᵀ v`` on Python floats: a world vector in the body frame (q scalar-first, body to world)."""
    w, x, y, z = q
    a, b, c = v
    return ((1 - 2 * (y * y + z * z)) * a + 2 * (x * y + w * z) * b + 2 * (x * z - w * y) * c,
            2 * (x * y - w * z) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + w * x) * c,
            2 * (x * z + w * y) * a + 2 * (y * z - w * x) * b + (1 - 2 * (x * x + y * y)) * c)


class _Blocks:
    """Standard normal rows of width ``n`` from ``rng``, drawn 1024 rows at a time."""

    def __init__(self, rng, n):
        self.rng, self.n, self.i, self.buf = rng, n, 1024, None

    def __call__(self):
        if self.i >= 1024:
            self.buf = self.rng.standard_normal((1024, self.n)).tolist()
            self.i = 0
        self.i += 1
        return self.buf[self.i - 1]


class SensorStream:
    """The messages of one sensor step, packed (see the module docstring for content and units)."""

    def __init__(self, cfg, rng, packer: mf.Packer):
        self.packer = packer
        self.gyro_sd = max(cfg.gyro_noise_sd_rad_s, IMU_NOISE_FLOOR[0])
        self.accel_sd = max(cfg.accel_noise_sd_mps2, IMU_NOISE_FLOOR[1])
        self.gyro_bias = (cfg.gyro_bias_sd_rad_s * rng.standard_normal(3)).tolist()
        self.noise = _Blocks(rng, 11)  # gyro 3, accel 3, mag 3, baro 1, spare
        self.pos_var = max(cfg.mocap_pos_noise_sd_m, 1e-4) ** 2
        self.att_var = MOCAP_ATT_NOISE_SD_RAD ** 2

    def hil_sensor(self, t_us: int, q, omega_B, f_B, p_W) -> bytes:
        n = self.noise()
        gs, as_ = self.gyro_sd, self.accel_sd
        b = self.gyro_bias
        mag = _world_to_body(q, MAG_FIELD_W_GAUSS)
        alt = HOME_ALT_M - p_W[2] + BARO_NOISE_SD_M * n[9]
        return self.packer.pack(
            mf.HIL_SENSOR, t_us,
            f_B[0] + as_ * n[3], f_B[1] + as_ * n[4], f_B[2] + as_ * n[5],
            omega_B[0] + b[0] + gs * n[0], omega_B[1] + b[1] + gs * n[1], omega_B[2] + b[2] + gs * n[2],
            mag[0] + MAG_NOISE_SD_GAUSS * n[6], mag[1] + MAG_NOISE_SD_GAUSS * n[7], mag[2] + MAG_NOISE_SD_GAUSS * n[8],
            _pressure_hpa(alt), 0.0, alt, 15.0 - 0.0065 * alt, HIL_SENSOR_FIELDS, 0)

    def odometry(self, t_us: int, p_W, q) -> bytes:
        cov = [0.0] * 21
        cov[0] = cov[6] = cov[11] = self.pos_var
        cov[15] = cov[18] = cov[20] = self.att_var
        vcov = [math.nan] + [0.0] * 20  # velocity unknown
        nan = math.nan
        return self.packer.pack(mf.ODOMETRY, t_us, p_W[0], p_W[1], p_W[2], *q, nan, nan, nan, nan, nan, nan,
                                *cov, *vcov, mf.mavlink.MAV_FRAME_LOCAL_NED, mf.mavlink.MAV_FRAME_BODY_FRD, 0,
                                mf.mavlink.MAV_ESTIMATOR_TYPE_VISION, 100)

    def state(self, t_us: int, q, omega_B, p_W, v_W, f_B) -> bytes:
        """Ground truth: lat/lon degE7 around the home (flat earth), alt mm, velocity cm/s,
        airspeed cm/s (no wind), specific force mG (MAVLink's integer units, clipped to int16)."""
        speed = min(65535, int(100.0 * math.sqrt(v_W[0] ** 2 + v_W[1] ** 2 + v_W[2] ** 2)))
        v0, v1, v2 = (int(max(-32767.0, min(32767.0, 100.0 * x))) for x in v_W)
        a0, a1, a2 = (int(max(-32767.0, min(32767.0, _MG_PER_MPS2 * x))) for x in f_B)
        return self.packer.pack(mf.HIL_STATE_QUATERNION, t_us, *q, *omega_B,
                                int(HOME_LAT_E7 + _DEGE7_PER_M_N * p_W[0]), int(HOME_LON_E7 + _DEGE7_PER_M_E * p_W[1]),
                                int(1000.0 * (HOME_ALT_M - p_W[2])), v0, v1, v2, speed, speed, a0, a1, a2)


def thrust_from_controls(c, thrust_max_N: float, esc_omega_min_ratio: float | None) -> np.ndarray:
    """Rotor thrusts, N, of PX4's motor outputs ``c`` (clipped to [0, 1]) on the vehicle's ESC curve:
    :func:`~pregme.controllers.base.motor_thrust_N` on Python floats (cheaper on 4 numbers; tested equal)."""
    r = esc_omega_min_ratio
    u = [1.0 if x > 1.0 else (x if x > 0.0 else 0.0) for x in c]
    if r is None:
        return np.array([thrust_max_N * x for x in u])
    return np.array([thrust_max_N * (r + (1.0 - r) * x) ** 2 for x in u])


def _quat_noise(q, n, sd=MOCAP_ATT_NOISE_SD_RAD):
    """``q ⊗ exp(sd n)`` normalised, on Python floats: a mocap frame's attitude (``n``: 3 standard normals)."""
    dx, dy, dz = sd * n[0], sd * n[1], sd * n[2]
    a = math.sqrt(dx * dx + dy * dy + dz * dz)
    c, k = (1.0, 0.5) if a < 1e-12 else (math.cos(0.5 * a), math.sin(0.5 * a) / a)
    w2, x2, y2, z2 = c, k * dx, k * dy, k * dz
    w1, x1, y1, z1 = q
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    r = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / r, x / r, y / r, z / r)


def fly_px4(scenario: str | Scenario, *, vehicle: str = "paper", seed: int = 0, duration_s: float | None = None,
            options: Px4SimOptions | None = None, record_hz: float = 100.0, perturb: bool = True,
            log=None) -> TrialResult:
    """Serve PX4 as its simulator and fly ``scenario`` with it; returns the trial (never raises for a
    failed flight or a link fault: see the module docstring). ``log``: a callable for progress lines."""
    from pregme.sim.arm_motion import scenario_for_vehicle
    from pregme.sim.plant import Plant

    wall0 = time.perf_counter()
    opt = options or Px4SimOptions()
    say = log or (lambda s: None)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    unsupported = sorted({f.kind for f in sc.faults} & set(UNSUPPORTED_FAULTS))
    if unsupported:
        raise ConfigError(f"scenario={sc.name!r}: fault kind {unsupported[0]!r} is not injected by px4-sim "
                          f"({UNSUPPORTED_FAULTS[unsupported[0]]}); valid: "
                          "mocap_dropout, imu_noise, motor_loss, payload_grab, payload_release, joint_stuck")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed={seed!r} must be an integer >= 0")
    duration = sc.duration_s if duration_s is None else duration_s
    if not (isinstance(duration, (int, float)) and 0.0 < duration <= 3600.0):
        raise ConfigError(f"duration_s={duration_s!r} must be in (0, 3600] s")
    cfg = sc.sensors
    # Random streams: run_trial's five (initial state and timing, mocap, IMU, encoders) and its
    # faults' (the sixth), then px4-sim's own: mocap attitude noise, IMU noise bursts.
    streams = np.random.SeedSequence(int(seed)).spawn(8)
    faults = None
    if sc.faults:
        from pregme.sim.faults import FaultInjector

        faults = FaultInjector(sc.faults, np.random.default_rng(streams[5]))
        sc, cfg = faults.prepare(sc, cfg)
    bursts = [f for f in sc.faults if f.kind == "imu_noise"]
    burst_noise = _Blocks(np.random.default_rng(streams[7]), 6)
    plant = Plant(vehicle=vehicle, payload=None if sc.payload == "none" else sc.payload,
                  scene=sc.scene, physics_dt=sc.physics_dt_s)
    sc = scenario_for_vehicle(sc, plant.params)  # grasping scenarios: the base's heights for its grasp point
    dt = plant.physics_dt
    vinfo = plant.vehicle_info
    s_div = _divisor(opt.sensor_rate_hz, dt, "sensor_rate_hz")
    rec_div = _divisor(record_hz, dt, "record_hz")
    arm_div = max(1, round(ARM_REF_PERIOD_S / dt))
    grid = math.lcm(s_div, rec_div, arm_div)   # the trial starts on a step where every clock ticks

    rng_init, rng_time, rng_mocap, rng_imu, _ = (np.random.default_rng(s) for s in streams[:5])
    att_noise = _Blocks(np.random.default_rng(streams[6]), 3)
    p0, yaw0, arm_dt0, mocap_phase, traj = trial_start(sc, cfg, duration, rng_init, rng_time, perturb=perturb)
    arm_reference = place_at_start(plant, sc, p0, yaw0, arm_dt0).reference
    weight_N = float(np.sum(plant.truth().rotor_thrust_N))  # reset() sets the thrust that carries it
    plant.hold_base(True)                                     # the stand
    n_rot = plant.n_rotors
    plant.set_rotor_commands(np.zeros(n_rot))

    # Mocap runs on PX4's clock from the start; the outages (the scenario's and the faults') are
    # in trial time and are moved onto PX4's clock when the trial starts.
    mocap = Mocap(cfg.replace(mocap_outages=()), rng_mocap, phase_s=mocap_phase)
    if faults is not None:   # (imu_noise is added to HIL_SENSOR here, not by the injector's Imu wrapper)
        faults.install(plant, mocap, _NoImu())
    mocap_att: dict[float, np.ndarray] = {}
    packer = mf.Packer()
    stream = SensorStream(cfg, rng_imu, packer)
    floor, vehicle_geoms = floor_and_vehicle_geoms(plant)
    lim = sc.limits
    cos_tilt_min = math.cos(math.radians(lim.max_tilt_deg))
    yaw_ref = sc.yaw_rad

    n_steps = int(round(duration / dt))
    n_rec = n_steps // rec_div + 1
    rec = {k: np.full((n_rec, *shape), np.nan) for k, shape in _series_shapes(n_rot, plant.n_joints).items()}
    object_names = tuple(plant.object_poses_W())
    for name in object_names:
        rec |= {f"obj_{name}_{k}": np.full((n_rec, *shape), np.nan) for k, shape in _OBJECT_SERIES.items()}
    pre = {"t_px4": [], "p": [], "v": [], "q": [], "rotor_cmd": [], "armed": [], "phase": []}
    PHASES = ("stand", "takeoff", "trial")

    status, message = ExitStatus.OK, ""
    link = client = None
    stats = {"hil_sensor": 0, "odometry": 0, "hil_state_quaternion": 0, "hil_actuator_controls": 0,
             "other_messages": 0, "first_reply_s": None, "released_s": None, "trial_start_px4_s": None,
             "settled_s": None}
    i_rec = 0
    k = 0
    k0 = None           # the trial's first step (PX4 clock)
    trial_wall0 = None  # wall clock at the trial's start; time spent waiting for PX4 in the trial
    wait_wall = 0.0
    trial_sensor_steps = 0
    try:
        link = SerialLink(opt.serial) if opt.serial else TcpLink(opt.host, opt.port, opt.connect_timeout_s)
        lockstep = opt.lockstep and opt.serial is None
        if opt.offboard:
            try:
                client = OffboardClient(opt.instance)
            except OSError as err:
                raise ConfigError(f"instance={opt.instance}: the offboard client cannot bind UDP "
                                  f"{14540 + opt.instance} ({err.strerror or err})") from None
        say(f"waiting for PX4 on {link.where} ...")
        link.accept()
        say(f"PX4 connected on {link.where}; {'lockstep' if lockstep else 'free-running'}")
        parser = mf.Parser(strict=link.strict)
        state_interval_us = HIL_STATE_INTERVAL_US
        next_state_us = 0
        thrust_cmd = np.zeros(n_rot)
        armed = False
        have_reply = False
        last_act_us = -1
        last_reply_wall = time.perf_counter()
        wall_start = time.perf_counter()
        phase = 0            # index into PHASES
        armed_at = offboard_at = released_at = None
        settle_since = None
        k_mocap = _first_step_at(mocap.next_capture_s, 0, dt)
        events = list(sc.events)
        k_event = None
        cmd_row = np.full(n_rot, np.nan)
        t_max, esc = float(vinfo.thrust_max_N), vinfo.esc_omega_min_ratio

        def handle(frames):
            """Take PX4's messages; returns True if an actuator message came."""
            nonlocal armed, last_act_us, thrust_cmd, state_interval_us, cmd_row
            got = False
            for msgid, _, _, v in frames:
                if msgid == mf.HIL_ACTUATOR_CONTROLS.msgid:
                    t_us, mode = v[0], v[_ACT_MODE]
                    if t_us < last_act_us:
                        raise LinkFault(ExitStatus.BAD_MESSAGE, f"HIL_ACTUATOR_CONTROLS out of order: time_usec "
                                                                f"{t_us} after {last_act_us} (t={k * dt:.3f} s)")
                    last_act_us = t_us
                    armed = bool(mode & MAV_MODE_FLAG_SAFETY_ARMED)
                    c = v[_ACT_CONTROLS:_ACT_CONTROLS + n_rot]
                    if armed:
                        if not math.isfinite(sum(c)):
                            raise LinkFault(ExitStatus.BAD_MESSAGE, f"HIL_ACTUATOR_CONTROLS controls[0:{n_rot}]="
                                                                    f"{list(c)} while armed (t={k * dt:.3f} s)")
                        thrust_cmd = thrust_from_controls(c, t_max, esc)
                    else:   # disarmed: motors off (PX4 sends 0, or NaN for outputs it does not drive)
                        thrust_cmd = np.zeros(n_rot)
                    cmd_row = thrust_cmd
                    stats["hil_actuator_controls"] += 1
                    got = True
                elif msgid == mf.COMMAND_LONG.msgid and v is not None:
                    if (int(v[_CMD_COMMAND]) == mf.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
                            and int(v[_CMD_PARAM1]) == mf.HIL_STATE_QUATERNION.msgid):
                        interval = v[_CMD_PARAM1 + 1]   # param2, µs
                        state_interval_us = int(interval) if interval > 0 else HIL_STATE_INTERVAL_US
                else:
                    stats["other_messages"] += 1
            return got

        def receive(timeout_s):
            data = link.recv(timeout_s)
            if data is None:
                return False
            try:
                return handle(parser.feed(data))
            except mf.FrameError as err:
                raise LinkFault(ExitStatus.BAD_MESSAGE, f"{err} (t={k * dt:.3f} s)") from None

        def record(i, tt, truth, p_ref, v_ref, a_ref):
            rec["t"][i] = tt
            rec["p"][i] = truth.p_W
            rec["v"][i] = truth.v_W
            rec["q"][i] = truth.q_WB
            rec["omega"][i] = truth.omega_B
            rec["p_d"][i] = p_ref
            rec["v_d"][i] = v_ref
            rec["a_d"][i] = a_ref
            rec["err"][i] = truth.p_W - p_ref
            rec["T"][i] = truth.thrust_N
            rec["tau"][i] = truth.torque_B
            rec["rotor_thrust"][i] = truth.rotor_thrust_N
            rec["rotor_cmd"][i] = cmd_row
            rec["joint_pos"][i] = truth.joint_pos
            rec["joint_ref"][i] = truth.joint_ref
            rec["ee_vel_rel"][i] = truth.ee_vel_rel_B
            rec["ee_acc_rel"][i] = truth.ee_acc_rel_B
            rec["delta_v"][i] = truth.delta_v_W
            rec["delta_w"][i] = truth.delta_w_B
            if mocap.latest is not None:
                rec["p_meas"][i] = mocap.latest.p_W
                rec["mocap_stamp"][i] = mocap.latest.stamp - k0 * dt
            rec["mocap_valid"][i] = float(mocap.valid(k * dt))
            rec["fault_active"][i] = 0.0 if faults is None else faults.active(tt)
            rec["ctrl_status"][i] = 0.0    # no controller flags on our side (PX4's are in its own log)
            if object_names:
                held = plant.attached
                for name, (p_obj, q_obj) in plant.object_poses_W().items():
                    rec[f"obj_{name}_p"][i] = p_obj
                    rec[f"obj_{name}_q"][i] = q_obj
                    rec[f"obj_{name}_held"][i] = float(name == held)

        while True:
            # ---- work at step boundary k (PX4 clock t = k dt) before the physics goes on
            t = k * dt
            kt = None if k0 is None else k - k0        # trial step
            if kt is not None and k % arm_div == 0:   # (before the trial the arm holds its first pose)
                plant.set_arm_reference(*arm_reference(kt * dt))
            if kt is not None and events and k >= k_event:
                failed = apply_due_events(plant, events, kt * dt)
                if failed is not None:
                    status, message = ExitStatus.DIVERGED, failed
                    break
                k_event = k0 + _first_step_at(events[0].t_s, kt, dt) if events else None
            nxt = [(k // s_div + 1) * s_div, (k // arm_div + 1) * arm_div, k_mocap]
            if kt is not None:
                nxt += [(k // rec_div + 1) * rec_div, k0 + n_steps]
                if k_event is not None:
                    nxt.append(k_event)
            k_next = min(nxt)
            plant.step(k_next - k)
            k = k_next
            t = k * dt
            if k >= k_mocap and mocap.next_capture_s <= t + 1e-9:
                qpos = plant.data.qpos
                dropped_before = mocap.frames_dropped
                mocap.capture(t, qpos[0:3] * _FLIP)
                if mocap.frames_dropped == dropped_before:   # taken, not lost: its attitude too
                    mocap_att[t] = _quat_noise((qpos[3:7] * _QFLIP).tolist(), att_noise())
                k_mocap = _first_step_at(mocap.next_capture_s, k, dt)
            kt = None if k0 is None else k - k0
            if kt is not None and kt % rec_div == 0:
                tt = kt * dt
                truth = plant.truth()
                r = traj(tt)
                status, message = stop_check(plant, truth, r.p_W, tt, lim, floor, vehicle_geoms, cos_tilt_min)
                record(i_rec, tt, truth, r.p_W, r.v_W, r.a_W)
                i_rec += 1
                if status is not ExitStatus.OK:
                    break
            if kt is not None and kt >= n_steps:
                break
            if k % s_div:
                continue

            # ---- a sensor step: the messages, then PX4's answer
            t_us = int(round(t * 1e6))
            if faults is not None and k0 is not None:
                faults.tick((k - k0) * dt)   # as run_trial at each controller tick, before the command
            q, w, f = plant.imu_truth()
            qpos, qvel = plant.data.qpos, plant.data.qvel
            p_W = (qpos[0] * 1.0, -qpos[1], -qpos[2])
            w = w_true = w.tolist()
            f = f_true = f.tolist()
            if bursts and k0 is not None:
                sd = sum(b.magnitude for b in bursts if b.active((k - k0) * dt))
                if sd > 0.0:
                    n = burst_noise()
                    a = IMU_ACCEL_PER_GYRO_SD * sd
                    w = [w[0] + sd * n[0], w[1] + sd * n[1], w[2] + sd * n[2]]
                    f = [f[0] + a * n[3], f[1] + a * n[4], f[2] + a * n[5]]
            out = stream.hil_sensor(t_us, q.tolist(), w, f, p_W)
            stats["hil_sensor"] += 1
            for frame in mocap.poll(t):
                out += stream.odometry(int(round(frame.stamp * 1e6)), frame.p_W.tolist(),
                                       mocap_att.pop(frame.stamp))
                stats["odometry"] += 1
            if t_us >= next_state_us:
                next_state_us = t_us + state_interval_us
                v_W = (qvel[0], -qvel[1], -qvel[2])
                out += stream.state(t_us, q.tolist(), w_true, p_W, v_W, f_true)
                stats["hil_state_quaternion"] += 1
            link.send(out)

            # Offboard client: the setpoint of this phase.
            if client is not None:
                if phase == 2:
                    r = traj((k - k0) * dt)
                    client.tick(t, r.p_W, r.v_W, r.a_W, yaw_ref)
                else:
                    lift = opt.takeoff_lift_m if phase == 0 else 0.0
                    client.tick(t, (p0[0], p0[1], p0[2] - lift), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw_ref)

            if lockstep and have_reply:
                # Lockstep: block (select with a timeout) until PX4 has answered this step.
                w_wait = time.perf_counter()
                deadline = w_wait + opt.stall_timeout_s
                while not receive(max(0.0, deadline - time.perf_counter())):
                    if time.perf_counter() >= deadline:
                        raise LinkFault(ExitStatus.STALLED, f"no HIL_ACTUATOR_CONTROLS within {opt.stall_timeout_s:g} s "
                                                            f"of the sensor step at t={t:.3f} s (lockstep stall)")
                if k0 is not None:
                    wait_wall += time.perf_counter() - w_wait
            else:
                # Paced by the wall clock: sleep until this step is due, then take what has come.
                due = wall_start + t
                got = False
                while True:   # select() sleeps until data or the step's time; then once without waiting
                    remaining = due - time.perf_counter()
                    got = receive(max(0.0, remaining)) or got
                    if remaining <= 0.0:
                        break
                now = time.perf_counter()
                if got:
                    last_reply_wall = now
                    if not have_reply:
                        have_reply = True
                        stats["first_reply_s"] = t
                        say(f"PX4's first actuator message at t={t:.3f} s")
                        if lockstep:
                            wall_start = now - t
                elif not have_reply and now - wall_start > opt.first_reply_timeout_s:
                    raise LinkFault(ExitStatus.STALLED, f"no HIL_ACTUATOR_CONTROLS within {opt.first_reply_timeout_s:g} s "
                                                        "of the first sensor step (PX4 did not start)")
                elif have_reply and now - last_reply_wall > opt.stall_timeout_s:
                    raise LinkFault(ExitStatus.STALLED, f"no HIL_ACTUATOR_CONTROLS for {opt.stall_timeout_s:g} s "
                                                        f"(t={t:.3f} s)")
            plant.set_rotor_commands(thrust_cmd)
            if k0 is not None:
                trial_sensor_steps += 1

            # ---- phases: stand -> take-off -> trial
            if armed and armed_at is None:
                armed_at = t
                say(f"PX4 armed at t={t:.3f} s")
            if client is not None and client.offboard_s is not None and offboard_at is None:
                offboard_at = t
                say(f"PX4 in offboard at t={t:.3f} s")
            if phase < 2 or k % (s_div * 25) == 0:   # the slower checks at 10 Hz in the trial
                # Our client switches to offboard first, then arms (px4_offboard); without it only arming counts.
                if client is not None and offboard_at is None and t > opt.offboard_timeout_s:
                    raise LinkFault(ExitStatus.NO_OFFBOARD, f"PX4 did not enter offboard within "
                                                            f"{opt.offboard_timeout_s:g} s (offboard client: {client.state})")
                if armed_at is None and t > opt.arm_timeout_s:
                    raise LinkFault(ExitStatus.NOT_ARMED, f"PX4 did not arm within {opt.arm_timeout_s:g} s"
                                    + (f" (offboard client: {client.state})" if client else ""))
                if armed_at is not None and not armed:
                    raise LinkFault(ExitStatus.NOT_ARMED, f"PX4 disarmed at t={t:.3f} s")
                if client is not None and armed_at is not None and client.main_mode != PX4_MAIN_MODE_OFFBOARD:
                    raise LinkFault(ExitStatus.NO_OFFBOARD, f"PX4 left offboard at t={t:.3f} s")
            if phase == 2:
                continue
            going = armed_at
            if going is not None and t - going > opt.takeoff_timeout_s:
                raise LinkFault(ExitStatus.NO_TAKEOFF, f"the vehicle did not {'lift off' if phase == 0 else 'settle'} "
                                                       f"within {opt.takeoff_timeout_s:g} s of arming")
            truth = plant.truth()
            if k % (s_div * 25) == 0:
                pre["t_px4"].append(t)
                pre["p"].append(truth.p_W)
                pre["v"].append(truth.v_W)
                pre["q"].append(truth.q_WB)
                pre["rotor_cmd"].append(thrust_cmd.copy())
                pre["armed"].append(float(armed))
                pre["phase"].append(float(phase))
            if phase == 0:
                tilt_c = 1.0 - 2.0 * (truth.q_WB[1] ** 2 + truth.q_WB[2] ** 2)
                if armed and going is not None and truth.thrust_N * tilt_c >= weight_N:
                    plant.hold_base(False)
                    phase, released_at = 1, t
                    stats["released_s"] = t
                    say(f"lifted off the stand at t={t:.3f} s")
                continue
            st, msg = stop_check(plant, truth, p0, t, lim, set(), np.zeros(len(vehicle_geoms), bool), cos_tilt_min)
            if st is not ExitStatus.OK:
                status, message = st, f"before the trial (PX4 clock): {msg}"
                break
            # Settled where the stand held it (run_trial's start, perturbation included): the trial
            # then begins with run_trial's initial offset from the reference.
            near = (np.linalg.norm(truth.p_W - p0) < opt.settle_band_m
                    and np.linalg.norm(truth.v_W) < opt.settle_band_m)
            settle_since = (settle_since if settle_since is not None else t) if near else None
            if settle_since is not None and t - settle_since >= opt.settle_s and k % grid == 0:
                phase, k0 = 2, k
                mocap.cfg = cfg.replace(mocap_outages=tuple((a + t, b + t) for a, b in cfg.mocap_outages))
                stats["settled_s"] = t - released_at
                stats["trial_start_px4_s"] = t
                k_event = k0 + _first_step_at(events[0].t_s, -1, dt) if events else None
                say(f"settled at the start; the trial starts at t={t:.3f} s (PX4 clock)")
                truth = plant.truth()
                r = traj(0.0)
                record(0, 0.0, truth, r.p_W, r.v_W, r.a_W)
                i_rec = 1
                trial_wall0, trial_cpu0 = time.perf_counter(), time.process_time()
    except LinkFault as fault:
        status, message = fault.status, fault.message
    finally:
        wall_end, cpu_end = time.perf_counter(), time.process_time()
        if client is not None:
            client.close()
        if link is not None:
            link.close()
    say(f"{status.name}{': ' + message if message else ''}")

    series = {kk: v[:i_rec] for kk, v in rec.items()}
    t_end = 0.0 if k0 is None else (k - k0) * dt
    w0_, w1_ = sc.window
    metrics = compute_metrics(series, window=(w0_, min(w1_, t_end)), steady_band_m=sc.steady_band_m)
    pretrial = {kk: np.array(v, dtype=float) for kk, v in pre.items()}
    info = {"vehicle": vehicle, "runner": "px4-sitl", "physics_dt_s": dt, "record_hz": float(record_hz),
            "duration_s": float(duration), "steps": int(0 if k0 is None else k - k0),
            "sensor_rate_hz": float(opt.sensor_rate_hz), "lockstep": bool(opt.lockstep and not opt.serial),
            "link": opt.serial or f"tcp:{opt.host}:{opt.port}", "px4_clock_s": k * dt,
            "mocap_frames": mocap.frames_taken, "mocap_dropped": mocap.frames_dropped,
            "initial_p_W": p0.tolist(), "initial_yaw_rad": float(yaw0), "arm_time_shift_s": float(arm_dt0),
            "mocap_phase_s": float(mocap_phase), "scenario_source": sc.source,
            "faults": [] if faults is None else faults.describe(),
            "messages": stats, "offboard": None if client is None else client.describe(),
            "pretrial_phases": list(PHASES)}
    if trial_wall0 is not None and trial_sensor_steps:
        # Wall time of the trial per sensor step: all of it, and ours alone (less the waits for PX4).
        total = wall_end - trial_wall0
        info["trial_wall"] = {"s": total, "sensor_steps": trial_sensor_steps, "waiting_for_px4_s": wait_wall,
                              "per_step_us": 1e6 * total / trial_sensor_steps,
                              "ours_per_step_us": 1e6 * (total - wait_wall) / trial_sensor_steps,
                              "cpu_per_step_us": 1e6 * (cpu_end - trial_cpu0) / trial_sensor_steps,
                              "real_time_factor": t_end / total if total > 0 else None}
    return Px4TrialResult(sc.name, "px4-sitl", int(seed), status, message, t_end, time.perf_counter() - wall0,
                          series, metrics, info, pretrial)


@dataclass
class Px4TrialResult(TrialResult):
    """A trial flown by PX4: run_trial's result plus ``pretrial`` (PX4 clock ``t_px4``, truth ``p``,
    ``v``, ``q``, ``rotor_cmd`` N, ``armed``, ``phase`` index into ``info["pretrial_phases"]``, at 10 Hz)."""

    pretrial: dict = field(default_factory=dict)

    def save(self, out_dir) -> None:
        """``series.npz`` and ``summary.json`` (as run_trial's), ``pretrial.npz`` and our side's ``trial.ulg``."""
        from pregme.sim.plant import Plant
        from pregme.sim.ulog import write_trial_ulog

        super().save(out_dir)
        out = Path(out_dir)
        np.savez_compressed(out / "pretrial.npz", **self.pretrial)
        if len(self.series["t"]):
            write_trial_ulog(self, out / "trial.ulg", vehicle=Plant(vehicle=self.info["vehicle"]).vehicle_info)
