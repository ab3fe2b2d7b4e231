"""PX4's side of the simulator link, played with pymavlink for the tests (not shipped).

Written from PX4's documented protocol (user guide "Simulator MAVLink API";
shared/reference/px4-simulator-interface.md), independent of pregme.sim.mavlink_frames: it
connects to TCP 4560 + instance, says HEARTBEAT and asks for HIL_STATE_QUATERNION every 5 ms,
answers every HIL_SENSOR (id 0) with one HIL_ACTUATOR_CONTROLS stamped with that sensor time,
and checks what it gets (message set, units, fields_updated, monotonic time_usec). Its "flight
controller" is tests/hover_controller.HoverController on the ground truth of
HIL_STATE_QUATERNION, so a wrong frame, unit or sign there makes the vehicle fall.

``fault``: make one of the link faults happen at ``fault_at_s`` (PX4 time): "disconnect",
"stall" (stop answering), "out_of_order", "nan", "garbage" (bytes that start no frame),
"bad_crc", "never_arm".
"""

from __future__ import annotations

import math
import socket
import threading
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from pregme.controllers.base import Reference, SensorData, motor_command

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0   # where the simulator puts its home (its docstring)
R_EARTH = 6378137.0


class Px4Peer(threading.Thread):
    def __init__(self, port: int, vehicle, hover_p_W, *, arm_at_s: float = 0.2, fault: str | None = None,
                 fault_at_s: float = math.inf, stop_after_s: float = math.inf, hover: bool = True,
                 arm_when=None, pty_fd: int | None = None):
        super().__init__(daemon=True)
        from hover_controller import HoverController

        self.port, self.vehicle = port, vehicle
        self.ctrl = HoverController(vehicle)
        self.hover_p_W = np.asarray(hover_p_W, float)
        self.arm_at_s, self.fault, self.fault_at_s, self.stop_after_s = arm_at_s, fault, fault_at_s, stop_after_s
        self.hover = hover
        self.arm_when = arm_when  # a callable: armed now (e.g. by the offboard client's command)
        self.pty_fd = pty_fd      # HITL: the master side of a pseudo-terminal instead of TCP
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = False
        self.counts: dict[str, int] = {}
        self.sensor_times: list[int] = []
        self.sensor_walls: list[float] = []
        self.odometry_times: list[int] = []
        self.state_times: list[int] = []
        self.last_sensor = None
        self.last_odometry = None
        self.state = None
        self.problems: list[str] = []
        self.closed_by_sim = False
        self.error = None

    # ---- what the simulator sent, in SI and NED (the conversions are the protocol's units)
    def truth_from_state(self, m):
        dn = math.radians(m.lat * 1e-7 - LAT0) * R_EARTH
        de = math.radians(m.lon * 1e-7 - LON0) * R_EARTH * math.cos(math.radians(LAT0))
        p = np.array([dn, de, -(m.alt * 1e-3 - ALT0)])
        v = np.array([m.vx, m.vy, m.vz]) * 0.01
        return p, v, np.array(m.attitude_quaternion, float), np.array([m.rollspeed, m.pitchspeed, m.yawspeed])

    def _send(self, sock, msg):
        sock.sendall(msg.pack(self.mav))

    def controls(self, t_s):
        if self.state is None or not self.hover:
            return [0.0] * 16
        p, v, q, w = self.truth_from_state(self.state)
        sd = SensorData(t=t_s, p_W=p, v_W=v, q_WB=q, omega_B=w, accel_B=np.zeros(3), joint_pos=np.zeros(6),
                        joint_vel=np.zeros(6), mocap_stamp=t_s, mocap_new=True, mocap_valid=True)
        ref = Reference(p_W=self.hover_p_W, v_W=np.zeros(3), a_W=np.zeros(3), yaw=0.0, new_manoeuvre=False)
        f = self.ctrl.update(sd, ref, 0.004).rotor_thrust_N
        return list(motor_command(f, self.vehicle)) + [0.0] * 12

    def run(self):
        try:
            self._run()
        except Exception as err:  # reported by the test
            self.error = err

    def _run(self):
        if self.pty_fd is not None:
            return self._talk(_PtyLink(self.pty_fd))
        deadline = time.monotonic() + 20.0
        while True:
            try:
                sock = socket.create_connection(("127.0.0.1", self.port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.02)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(15.0)
        with sock:
            self._talk(sock)

    def _talk(self, sock):
        self._send(sock, mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0, 3))
        self._send(sock, mavlink.MAVLink_command_long_message(0, 0, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                              mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 5000, 0, 0, 0, 0, 0))
        last_act = 0
        if True:
            while True:
                try:
                    data = sock.recv(65536)
                except (socket.timeout, OSError):
                    return
                if not data:
                    self.closed_by_sim = True
                    return
                for m in self.mav.parse_buffer(data) or []:
                    kind = m.get_type()
                    self.counts[kind] = self.counts.get(kind, 0) + 1
                    if kind == "HIL_STATE_QUATERNION":
                        self.state = m
                        self.state_times.append(m.time_usec)
                    elif kind == "ODOMETRY":
                        self.last_odometry = m
                        self.odometry_times.append(m.time_usec)
                    elif kind == "HIL_SENSOR":
                        if self.sensor_times and m.time_usec <= self.sensor_times[-1]:
                            self.problems.append(f"time_usec {m.time_usec} after {self.sensor_times[-1]}")
                        self.sensor_times.append(m.time_usec)
                        self.sensor_walls.append(time.perf_counter())
                        self.last_sensor = m
                        t = m.time_usec * 1e-6
                        if t > self.stop_after_s:
                            return
                        if self.fault and t >= self.fault_at_s:
                            if self.fault == "disconnect":
                                return
                            if self.fault == "stall":
                                continue
                            if self.fault == "garbage":
                                sock.sendall(b"\x00\x01\x02hello")
                                continue
                        armed = (self.arm_when() if self.arm_when else t >= self.arm_at_s) and self.fault != "never_arm"
                        ctl = self.controls(t) if armed else [0.0] * 16
                        stamp = m.time_usec
                        if self.fault == "out_of_order" and t >= self.fault_at_s:
                            stamp = last_act - 4000
                        if self.fault == "nan" and t >= self.fault_at_s:
                            ctl[1] = float("nan")
                        last_act = stamp
                        msg = mavlink.MAVLink_hil_actuator_controls_message(
                            stamp, ctl, (mavlink.MAV_MODE_FLAG_SAFETY_ARMED | 1) if armed else 0, 1)
                        raw = bytearray(msg.pack(self.mav))
                        if self.fault == "bad_crc" and t >= self.fault_at_s:
                            raw[-1] ^= 0xFF
                        sock.sendall(bytes(raw))


class OffboardEndpoint(threading.Thread):
    """PX4's offboard API link (UDP, PX4's side): heartbeats to 14540 + instance, estimator ready,
    arms on MAV_CMD_COMPONENT_ARM_DISARM and enters offboard on MAV_CMD_DO_SET_MODE (custom main
    mode 6) unless ``refuse_offboard``; records what the client sent."""

    def __init__(self, instance: int, *, refuse_offboard: bool = False):
        super().__init__(daemon=True)
        self.addr = ("127.0.0.1", 14540 + instance)
        self.refuse_offboard = refuse_offboard
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.armed = False
        self.main_mode = 0
        self.setpoints = []
        self.commands = []
        self.stop = threading.Event()

    def _say(self):
        hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                               (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
                                               | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                               self.main_mode << 16, mavlink.MAV_STATE_STANDBY, 3)
        st = mavlink.MAVLink_estimator_status_message(0, 0x3FF, 0, 0, 0, 0, 0, 0, 0, 0)
        text = mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, b"Ready for takeoff!")
        for m in (hb, st, text):
            try:
                self.sock.sendto(m.pack(self.mav), self.addr)
            except OSError:
                pass

    def run(self):
        next_hb = 0.0
        while not self.stop.is_set():
            if time.monotonic() >= next_hb:
                self._say()
                next_hb = time.monotonic() + 0.05
            try:
                data, _ = self.sock.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            for m in self.mav.parse_buffer(data) or []:
                kind = m.get_type()
                if kind == "SET_POSITION_TARGET_LOCAL_NED":
                    self.setpoints.append(m)
                elif kind == "COMMAND_LONG":
                    self.commands.append(m)
                    if m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                        self.armed = m.param1 == 1.0
                    elif m.command == mavlink.MAV_CMD_DO_SET_MODE and not self.refuse_offboard:
                        self.main_mode = int(m.param2)
                    self._say()
        self.sock.close()


class _PtyLink:
    """The master side of a pseudo-terminal with a socket's recv/sendall (a Pixhawk on USB, played)."""

    def __init__(self, fd):
        self.fd = fd

    def recv(self, n):
        import os
        import select

        r, _, _ = select.select([self.fd], [], [], 15.0)
        if not r:
            raise socket.timeout()
        try:
            return os.read(self.fd, n)
        except OSError:
            return b""

    def sendall(self, data):
        import os

        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view):]
