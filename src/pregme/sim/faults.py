"""Faults in flight, applied: :class:`FaultInjector` acts on one trial's plant and sensors.

What each fault kind does, its fields and defaults: :mod:`pregme.scenarios.faults` (a scenario's
``[[faults]]``, ``pregme run --fault``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pregme.errors import ConfigError
from pregme.scenarios.faults import IMU_ACCEL_PER_GYRO_SD, PARKED_PAYLOAD_P_W, Fault, check_combination


class FaultInjector:
    """Applies a scenario's faults to one trial's plant and sensors (used by the runner).

    Call :meth:`prepare` before the plant is built, :meth:`install` once the plant and sensors
    exist, :meth:`tick` at every controller tick (before the command), and :meth:`active` when
    recording.

    Parameters
    ----------
    faults : sequence of Fault
    rng : numpy.random.Generator
        This trial's stream for the faults' own noise (IMU bursts).
    """

    def __init__(self, faults, rng: np.random.Generator):
        self.faults = tuple(faults)
        check_combination(self.faults)
        self._rng = rng
        self._efficiency = np.ones(0)           # per rotor, sized at install()
        self.n_rotors, self.n_joints = 0, 0     # the plant's N and k (install())
        self._stuck: dict[int, float] = {}   # joint index -> held angle, rad
        self._done: set[int] = set()          # indices of instantaneous faults already applied
        self._plant = None
        self._payload: str | None = None

    # -------------------------------------------------------------- before the plant exists
    def prepare(self, scenario, sensors):
        """The scenario and sensor settings this trial needs: mocap outages for the dropouts, a
        payload for the payload faults."""
        outages = [(f.t_s, f.t_s + f.duration_s) for f in self.faults if f.kind == "mocap_dropout"]
        outages = [(t0, min(t1, 1.0e6)) for t0, t1 in outages if t1 > t0]
        if outages:
            sensors = sensors.replace(mocap_outages=tuple(sensors.mocap_outages) + tuple(outages))
        kinds = {f.kind for f in self.faults}
        if "payload_grab" in kinds:
            if scenario.payload != "none":
                raise ConfigError(f"faults: payload_grab needs a scenario without a payload; {scenario.name!r} "
                                  f"has payload={scenario.payload!r}; valid: a scenario with payload = 'none'")
            scenario = dataclasses.replace(scenario, payload="shaker", payload_start_p_W=PARKED_PAYLOAD_P_W)
        if "payload_release" in kinds:
            if scenario.payload == "none":
                scenario = dataclasses.replace(scenario, payload="shaker")
            elif scenario.payload_start_p_W is not None:
                raise ConfigError(f"faults: payload_release needs the payload held from the start; "
                                  f"{scenario.name!r} starts with its {scenario.payload} free")
        self._payload = None if scenario.payload == "none" else scenario.payload
        return scenario, sensors

    # -------------------------------------------------------------- once the plant exists
    def install(self, plant, mocap, imu) -> None:
        """Wrap the plant's and the sensors' methods that the faults act on (only those)."""
        self._plant = plant
        self.n_rotors, self.n_joints = plant.n_rotors, plant.n_joints
        for i, f in enumerate(self.faults):  # the scenario checked the targets against any vehicle; now this one
            if f.kind == "motor_loss" and not 1 <= f.target <= self.n_rotors:
                raise ConfigError(f"faults[{i}] motor_loss target={f.target} is not a rotor of this vehicle; "
                                  f"valid: a rotor number in [1, {self.n_rotors}]")
            if f.kind == "joint_stuck" and not 0 <= f.target < self.n_joints:
                raise ConfigError(f"faults[{i}] joint_stuck target={f.target} is not an arm joint of this vehicle; "
                                  + (f"valid: a joint index in [0, {self.n_joints - 1}]" if self.n_joints
                                     else "valid: none, it has no arm"))
        self._efficiency = np.ones(self.n_rotors)
        kinds = {f.kind for f in self.faults}
        if "motor_loss" in kinds:
            set_rotor = plant.set_rotor_commands
            eff = self._efficiency

            def set_rotor_commands(thrust_cmd_N):
                set_rotor(np.asarray(thrust_cmd_N, dtype=float) * eff)
            plant.set_rotor_commands = set_rotor_commands
        if "joint_stuck" in kinds:
            set_arm = plant.set_arm_reference
            stuck = self._stuck

            def set_arm_reference(q_ref, qd_ref=None):
                if stuck:
                    q_ref = np.array(q_ref, dtype=float)
                    qd_ref = np.zeros(len(q_ref)) if qd_ref is None else np.array(qd_ref, dtype=float)
                    for j, angle in stuck.items():
                        q_ref[j], qd_ref[j] = angle, 0.0
                set_arm(q_ref, qd_ref)
            plant.set_arm_reference = set_arm_reference
        spikes = [f for f in self.faults if f.kind == "latency_spike"]
        if spikes:
            capture = mocap.capture
            nominal = mocap.cfg
            spiked = {id(f): nominal.replace(mocap_latency_s=min(nominal.mocap_latency_s + f.magnitude, 1.0))
                      for f in spikes}

            def capture_with_spikes(t, p_true_W):
                for f in spikes:
                    if f.active(t):
                        mocap.cfg = spiked[id(f)]
                        break
                try:
                    capture(t, p_true_W)
                finally:
                    mocap.cfg = nominal
            mocap.capture = capture_with_spikes
        bursts = [f for f in self.faults if f.kind == "imu_noise"]
        if bursts:
            sample = imu.sample
            rng = self._rng

            def sample_with_bursts(t, q_true_WB, omega_true_B, specific_force_true_B):
                sample(t, q_true_WB, omega_true_B, specific_force_true_B)
                sd = sum(f.magnitude for f in bursts if f.active(t))
                if sd > 0.0:
                    n = rng.standard_normal((2, 3))
                    imu.gyro = imu.gyro + sd * n[0]
                    imu.accel = imu.accel + IMU_ACCEL_PER_GYRO_SD * sd * n[1]
            imu.sample = sample_with_bursts

    def tick(self, t: float) -> None:
        """Switch the plant-side faults that are due at ``t`` (s) on or off."""
        plant = self._plant
        self._efficiency[:] = 1.0
        for i, f in enumerate(self.faults):
            if f.kind == "motor_loss" and f.active(t):
                self._efficiency[f.target - 1] *= 1.0 - f.magnitude
            elif f.kind == "joint_stuck":
                if f.active(t):
                    if f.target not in self._stuck:
                        self._stuck[f.target] = float(plant.joint_state()[0][f.target])
                else:
                    self._stuck.pop(f.target, None)
            elif f.kind in ("payload_grab", "payload_release") and i not in self._done and t >= f.t_s:
                self._done.add(i)
                if f.kind == "payload_release":
                    plant.release()
                else:
                    self._grab(f)

    def _grab(self, f: Fault) -> None:
        plant, obj = self._plant, self._payload
        if f.magnitude is not None:
            body = plant.model.body(obj).id
            scale = f.magnitude / float(plant.model.body_mass[body])
            plant.model.body_mass[body] *= scale
            plant.model.body_inertia[body] *= scale
        # Put the object's grasp point on the gripper's (attach welds the pose as it is).
        park = np.array(PARKED_PAYLOAD_P_W)
        plant.place_object(obj, park)
        offset = plant.object_grasp_point_W(obj) - park
        plant.place_object(obj, plant.gripper_grasp_point_W() - offset)
        plant.attach(obj)

    def imu_valid(self, t: float) -> bool:
        """False while an ``imu_dropout`` acts at ``t`` (s)."""
        return not any(f.kind == "imu_dropout" and f.active(t) for f in self.faults)

    def active(self, t: float) -> float:
        """How many faults act at ``t`` (s), for the ``fault_active`` series."""
        return float(sum(f.active(t) for f in self.faults))

    def describe(self) -> list[str]:
        """The faults in ``--fault`` form, for the trial's info."""
        return [f.spec() for f in self.faults]
