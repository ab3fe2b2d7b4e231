"""The offboard client of ``pregme px4-sim``: arms PX4, switches it to offboard, streams the reference.

It talks to PX4's offboard API link (SITL: PX4 listens on UDP 14580 + instance and sends to
14540 + instance, the port this client binds; it answers to where PX4's datagrams come from) with
pymavlink's message definitions: its messages are packed by pymavlink, and what PX4 streams on
that link (hundreds of messages per simulated second) is checked and skipped by the fast parser
of :mod:`pregme.sim.mavlink_frames`, which decodes only the few the client reads. Why pymavlink
and not MAVSDK: the simulator link already needs pymavlink's definitions, MAVSDK would add a gRPC
server binary and an asyncio loop, and this client must be stepped on the simulator's clock: in
lockstep PX4's time is the simulator's, so the client is a non-blocking
:meth:`OffboardClient.tick` that the simulator calls at every sensor step, which keeps the
setpoint stream on the simulated clock and the whole trial reproducible.

What it does, in order (each step retried every second until PX4 answers; MAVLink's common
messages and PX4's custom modes, PX4 user guide "Offboard mode"):

1. waits for PX4's HEARTBEAT; asks for ESTIMATOR_STATUS at 10 Hz (to time EKF2's alignment);
2. streams SET_POSITION_TARGET_LOCAL_NED (local NED, position + velocity + acceleration
   feed-forward + yaw; yaw rate ignored) at ``rate_hz`` from the start, as PX4 requires before
   and during offboard;
3. once EKF2 reports attitude and position (or ``ekf_wait_s`` has passed), sends
   MAV_CMD_DO_SET_MODE (custom main mode 6, OFFBOARD) until HEARTBEAT says offboard, then
   MAV_CMD_COMPONENT_ARM_DISARM until it says armed (the order of PX4's ROS 2 offboard example:
   switching while disarmed needs only the setpoint stream).

The setpoint comes from the caller at each tick (the simulator knows the trial's reference).
"""

from __future__ import annotations

import math
import socket

from pymavlink.dialects.v20 import common as mavlink

from pregme.sim import mavlink_frames as mf

PX4_MAIN_MODE_OFFBOARD = 6          # PX4's px4_custom_mode.h: main mode in bits 16-23 of custom_mode
# Position + velocity + acceleration (not force) + yaw used; yaw rate ignored (POSITION_TARGET_TYPEMASK).
SETPOINT_TYPE_MASK = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
# ESTIMATOR_STATUS flags that say EKF2 has aligned and has a local position.
EKF_READY_FLAGS = (mavlink.ESTIMATOR_ATTITUDE | mavlink.ESTIMATOR_VELOCITY_HORIZ | mavlink.ESTIMATOR_VELOCITY_VERT
                   | mavlink.ESTIMATOR_POS_HORIZ_REL | mavlink.ESTIMATOR_POS_VERT_ABS)


_HB, _EST, _TEXT = mf.HEARTBEAT, mf.ESTIMATOR_STATUS, mf.STATUSTEXT
_HB_CUSTOM_MODE, _HB_AUTOPILOT, _HB_BASE_MODE = _HB.index("custom_mode"), _HB.index("autopilot"), _HB.index("base_mode")
_EST_FLAGS, _TEXT_TEXT = _EST.index("flags"), _TEXT.index("text")


def offboard_port(instance: int) -> int:
    """The UDP port PX4 SITL's offboard link sends to (``mavlink start ... -o 14540+N``)."""
    return 14540 + instance


class OffboardClient:
    """Arms PX4, switches to offboard and streams setpoints; call :meth:`tick` at every sensor step.

    ``state`` is one of ``"waiting"`` (no PX4 heartbeat yet), ``"switching"`` (not yet in
    offboard), ``"arming"`` (in offboard, not armed), ``"offboard"`` (both). Times are PX4's clock
    (the simulator's), s.
    """

    def __init__(self, instance: int = 0, *, host: str = "127.0.0.1", rate_hz: float = 50.0,
                 ekf_wait_s: float = 20.0, retry_s: float = 1.0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, offboard_port(instance)))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self.peer = None             # where PX4's datagrams come from; we answer there
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.parser = mf.Parser(strict=False)
        self.period_s = 1.0 / rate_hz
        self.ekf_wait_s, self.retry_s = ekf_wait_s, retry_s
        self.state = "waiting"
        self.armed = False
        self.main_mode = None
        self.target = (1, 1)
        self.heartbeat_s = None      # first PX4 heartbeat
        self.ekf_ready_s = None      # first ESTIMATOR_STATUS with EKF_READY_FLAGS
        self.armed_s = None
        self.offboard_s = None
        self.statustexts: list[tuple[float, str]] = []
        self._next_setpoint = 0.0
        self._next_try = 0.0
        self.setpoints_sent = 0

    def close(self) -> None:
        self.sock.close()

    def _send(self, msg) -> None:
        if self.peer is None:
            return
        try:
            self.sock.sendto(msg.pack(self.mav), self.peer)
        except OSError:   # PX4 gone: the simulator link notices
            pass
        self.mav.seq = (self.mav.seq + 1) % 256

    def _receive(self, t: float) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            for msgid, sysid, compid, v in self.parser.feed(data):
                if msgid == _HB.msgid:
                    if v[_HB_AUTOPILOT] != mavlink.MAV_AUTOPILOT_PX4:
                        continue
                    self.peer = addr
                    if self.heartbeat_s is None:
                        self.heartbeat_s = t
                        self.target = (sysid, compid)
                        self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                      mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS, 100_000)
                    self.armed = bool(v[_HB_BASE_MODE] & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                    self.main_mode = (v[_HB_CUSTOM_MODE] >> 16) & 0xFF
                elif msgid == _EST.msgid and self.ekf_ready_s is None:
                    if v[_EST_FLAGS] & EKF_READY_FLAGS == EKF_READY_FLAGS:
                        self.ekf_ready_s = t
                elif msgid == _TEXT.msgid:
                    self.statustexts.append((t, v[_TEXT_TEXT].rstrip(b"\0").decode("ascii", "replace")))

    def _command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._send(mavlink.MAVLink_command_long_message(*self.target, command, 0, *p))

    def tick(self, t: float, p_W, v_W, a_W, yaw: float) -> None:
        """At PX4 time ``t`` (s): read what PX4 sent, send the setpoint (NED, SI) when due, and
        take the next step of the arm/offboard sequence."""
        self._receive(t)
        if self.heartbeat_s is None:
            return
        if t >= self._next_setpoint:
            self._next_setpoint = t + self.period_s
            self._send(mavlink.MAVLink_set_position_target_local_ned_message(
                int(t * 1000.0) & 0xFFFFFFFF, *self.target, mavlink.MAV_FRAME_LOCAL_NED, SETPOINT_TYPE_MASK,
                *map(float, p_W), *map(float, v_W), *map(float, a_W), float(yaw), 0.0))
            self.setpoints_sent += 1
        offboard = self.main_mode == PX4_MAIN_MODE_OFFBOARD
        if offboard and self.offboard_s is None:
            self.offboard_s = t
        if self.armed and self.armed_s is None:
            self.armed_s = t
        if self.armed and offboard:
            self.state = "offboard"
            return
        self.state = "switching" if not offboard else "arming"
        if t < self._next_try:
            return
        ekf_ok = self.ekf_ready_s is not None or t - self.heartbeat_s >= self.ekf_wait_s
        if not ekf_ok or t - self.heartbeat_s < 1.0:  # a second of setpoints before asking
            return
        self._next_try = t + self.retry_s
        if not offboard:
            self._command(mavlink.MAV_CMD_DO_SET_MODE, float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                          float(PX4_MAIN_MODE_OFFBOARD))
        else:
            self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def describe(self) -> dict:
        """What happened, for the trial's info (times on PX4's clock, s; None where it never did)."""
        def f(x):
            return None if x is None or not math.isfinite(x) else float(x)
        return {"state": self.state, "heartbeat_s": f(self.heartbeat_s), "ekf_ready_s": f(self.ekf_ready_s),
                "armed_s": f(self.armed_s), "offboard_s": f(self.offboard_s), "setpoints_sent": self.setpoints_sent,
                "statustexts": [f"{t:.3f} s: {s}" for t, s in self.statustexts[-20:]]}
