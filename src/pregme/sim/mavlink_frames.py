"""MAVLink framing for the PX4 simulator link: pack and parse the few messages of the hot loop.

``pregme px4-sim`` (:mod:`pregme.sim.px4_sitl`) exchanges a handful of messages with PX4 every
sensor step (250 per simulated second). pymavlink's own ``pack``/``parse_buffer`` cost about 13
and 23 µs per message in pure Python; this module frames and checks them with ``struct`` and the
C CRC of :mod:`binascii` (about 2 µs) and takes every definition (message id, field layout,
CRC_EXTRA) from pymavlink's generated ``common`` dialect, so nothing here restates the protocol.
``tests/test_px4_sitl.py`` checks both directions against pymavlink byte for byte.

The wire format (mavlink.io, "Packet Serialization"): MAVLink 2 frames are ``0xFD len incompat
compat seq sysid compid msgid[3] payload[len] crc[2] (signature[13] if incompat & 1)``; the
payload's trailing zero bytes are dropped on send and restored on receipt. MAVLink 1 frames are
``0xFE len seq sysid compid msgid payload crc``. The checksum is CRC-16/MCRF4XX over everything
after the start byte plus the message's CRC_EXTRA byte.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

STX_V2, STX_V1 = 0xFD, 0xFE
_HDR_V2 = struct.Struct("<BBBBBBBHB")  # stx, len, incompat, compat, seq, sysid, compid, msgid (24 bit)
_SIGNED = 0x01                          # incompat flag: a 13-byte signature follows the checksum
# CRC-16/MCRF4XX is the bit-reflected CRC-CCITT (polynomial 0x1021): the same CRC as binascii's
# crc_hqx over bit-reversed bytes, bit-reversed again (initial value 0xFFFF, no final xor).
_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def crc_mcrf4xx(data: bytes) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX, initial 0xFFFF) of ``data``."""
    c = binascii.crc_hqx(data.translate(_REV8), 0xFFFF)
    return (_REV8[c & 0xFF] << 8) | _REV8[c >> 8]


@dataclass(frozen=True)
class MessageDef:
    """One message as pymavlink's dialect defines it: id, CRC_EXTRA, wire layout, field names."""

    name: str
    msgid: int
    crc_extra: int
    layout: struct.Struct
    fields: tuple[str, ...]      # in wire order (pymavlink's ordered_fieldnames)

    @classmethod
    def of(cls, msg_class) -> "MessageDef":
        return cls(msg_class.msgname, msg_class.id, msg_class.crc_extra, msg_class.unpacker,
                   tuple(msg_class.ordered_fieldnames))

    def index(self, field: str) -> int:
        """Where ``field`` starts in the unpacked tuple (arrays are flattened into it)."""
        i = 0
        for name, fmt_len in zip(self.fields, _field_widths(self.layout.format)):
            if name == field:
                return i
            i += fmt_len
        raise KeyError(f"{self.name} has no field {field!r}")


def _field_widths(fmt: str) -> list[int]:
    """How many unpacked values each field of a ``struct`` format gives (``16f`` 16, ``50s`` 1)."""
    out, num = [], ""
    for ch in fmt.lstrip("<"):
        if ch.isdigit():
            num += ch
            continue
        out.append(1 if ch == "s" or not num else int(num))
        num = ""
    return out


# The messages of the simulator link (PX4's user guide, "Simulator MAVLink API").
HIL_SENSOR = MessageDef.of(mavlink.MAVLink_hil_sensor_message)
HIL_STATE_QUATERNION = MessageDef.of(mavlink.MAVLink_hil_state_quaternion_message)
HIL_ACTUATOR_CONTROLS = MessageDef.of(mavlink.MAVLink_hil_actuator_controls_message)
ODOMETRY = MessageDef.of(mavlink.MAVLink_odometry_message)
HEARTBEAT = MessageDef.of(mavlink.MAVLink_heartbeat_message)
COMMAND_LONG = MessageDef.of(mavlink.MAVLink_command_long_message)
# ... and those the offboard client reads on PX4's offboard link.
ESTIMATOR_STATUS = MessageDef.of(mavlink.MAVLink_estimator_status_message)
STATUSTEXT = MessageDef.of(mavlink.MAVLink_statustext_message)
_KNOWN = {d.msgid: d for d in (HIL_SENSOR, HIL_STATE_QUATERNION, HIL_ACTUATOR_CONTROLS, ODOMETRY,
                               HEARTBEAT, COMMAND_LONG, ESTIMATOR_STATUS, STATUSTEXT)}
# CRC_EXTRA of every message of the dialect (a frame of another message is checked, then skipped).
_CRC_EXTRA = {msgid: cls.crc_extra for msgid, cls in mavlink.mavlink_map.items()}


class Packer:
    """MAVLink 2 frames from one system/component, with the sequence number counted up."""

    def __init__(self, sysid: int = 1, compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1 + 50):
        self.sysid, self.compid, self.seq = sysid, compid, 0

    def pack(self, msg: MessageDef, *values) -> bytes:
        """A frame of ``msg`` with its fields ``values`` in wire order (arrays flattened)."""
        payload = msg.layout.pack(*values).rstrip(b"\0") or b"\0"
        hdr = _HDR_V2.pack(STX_V2, len(payload), 0, 0, self.seq, self.sysid, self.compid,
                           msg.msgid & 0xFFFF, msg.msgid >> 16)
        self.seq = (self.seq + 1) & 0xFF
        body = hdr[1:] + payload
        return hdr[:1] + body + struct.pack("<H", crc_mcrf4xx(body + bytes((msg.crc_extra,))))


class FrameError(ValueError):
    """A malformed frame: bad checksum, or bytes that are no MAVLink frame."""


class Parser:
    """Splits a byte stream into frames; decodes the known messages.

    ``feed(data)`` returns ``[(msgid, sysid, compid, values)]`` for every complete frame (``values``
    the wire-order tuple of a known message, None for another message of the dialect). Frames of
    unknown message ids are skipped (their checksum cannot be checked). ``strict`` (a TCP link):
    a bad checksum or stray bytes raise :class:`FrameError`; otherwise (a serial link) they are
    skipped and counted in ``bad_frames`` / ``junk_bytes``.
    """

    def __init__(self, strict: bool = True):
        self.strict = strict
        self.buf = bytearray()
        self.bad_frames = 0
        self.junk_bytes = 0

    def _junk(self, n: int) -> None:
        if self.strict:
            raise FrameError(f"{n} byte(s) that start no MAVLink frame (first 0x{self.buf[0]:02x})")
        self.junk_bytes += n
        del self.buf[:n]

    def feed(self, data: bytes) -> list[tuple[int, int, int, tuple | None]]:
        buf = self.buf
        buf += data
        out = []
        while buf:
            stx = buf[0]
            if stx != STX_V2 and stx != STX_V1:
                i2, i1 = buf.find(STX_V2), buf.find(STX_V1)
                cut = min(i for i in (i2, i1, len(buf)) if i >= 0)
                self._junk(cut)
                continue
            if stx == STX_V2:
                if len(buf) < 12:
                    break
                n = buf[1]
                end = 12 + n + (13 if buf[2] & _SIGNED else 0)
                if len(buf) < end:
                    break
                sysid, compid = buf[5], buf[6]
                msgid = buf[7] | (buf[8] << 8) | (buf[9] << 16)
                body, crc_at = bytes(buf[1:10 + n]), 10 + n
            else:
                if len(buf) < 8:
                    break
                n = buf[1]
                end = 8 + n
                if len(buf) < end:
                    break
                sysid, compid, msgid = buf[3], buf[4], buf[5]
                body, crc_at = bytes(buf[1:6 + n]), 6 + n
            extra = _CRC_EXTRA.get(msgid)
            if extra is not None:
                crc = buf[crc_at] | (buf[crc_at + 1] << 8)
                if crc != crc_mcrf4xx(body + bytes((extra,))):
                    if self.strict:
                        raise FrameError(f"MAVLink frame of message {msgid} with a bad checksum")
                    self.bad_frames += 1
                    del buf[:1]  # resynchronise on the next start byte
                    continue
                d = _KNOWN.get(msgid)
                values = None
                if d is not None:
                    payload = body[-n:] if n else b""
                    size = d.layout.size
                    if len(payload) > size:
                        payload = payload[:size]  # fields of a newer dialect than ours
                    values = d.layout.unpack(payload + bytes(size - len(payload)))
                out.append((msgid, sysid, compid, values))
            del buf[:end]
        return out
