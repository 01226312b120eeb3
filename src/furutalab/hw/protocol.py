"""The serial rig protocol: framed, checksummed, sequenced binary messages (docs/hardware.md, "Protocol").

A frame is ``A5 5A | len | type | seq (u16) | payload (len bytes) | crc (u16)``, little-endian, where the CRC is
CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final xor; the standard library's
``binascii.crc_hqx(data, 0xFFFF)``) over ``len, type, seq, payload``. The firmware sends a :data:`SAMPLE` every
period; the host answers with a :data:`COMMAND`. Each side counts what it rejects (bad CRC, bytes skipped while
hunting for the sync bytes, sequence numbers that are not newer than the last) and never acts on a rejected or
stale frame.

Sessions: the host starts each run with a :data:`HELLO` carrying a fresh 16-bit session id. It is the only frame
the firmware accepts whatever its sequence number: it disables the amplifier, makes the HELLO's sequence number
the last one applied (so the host's numbering may start again at 0 on a rig that stayed powered) and answers
with a sample that carries the new session id. A HELLO with the session id already running is a duplicate and is
ignored. Every later frame of the session (ZERO, COMMAND) must have a newer sequence number.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, field

__all__ = [
    "crc16",
    "encode",
    "Frame",
    "Parser",
    "SAMPLE",
    "COMMAND",
    "ZERO",
    "HELLO",
    "hello_payload",
    "sample_payload",
    "parse_sample",
    "command_payload",
    "parse_command",
    "MODES",
    "STATUS",
]

SYNC = b"\xa5\x5a"
COMMAND, ZERO, HELLO, SAMPLE = 0x01, 0x02, 0x03, 0x81
#: command modes: what the signed 16-bit value means
MODES = {"off": 0, "current": 1, "voltage": 2, "duty": 3}
#: command value scale: mA, mV, or duty / 32767
#: status bits of a sample
STATUS = {"enabled": 1, "watchdog": 2, "fault": 4, "estop": 8, "stale_command": 16}
MAX_PAYLOAD = 64

_SAMPLE = struct.Struct("<IiihHHH")  # t_us, arm counts, pendulum counts, current mA, status, last command seq, session
_COMMAND = struct.Struct("<BhB")  # mode, value, flags (bit 0: enable)


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``binascii.crc_hqx`` started at 0xFFFF; the firmware computes the same).

    Parameters
    ----------
    data : bytes
        The bytes checked.
    crc : int
        The initial value (0xFFFF), or the CRC so far when continuing over more data.

    Returns
    -------
    int
        The 16-bit CRC.

    Examples
    --------
    >>> hex(crc16(b"123456789"))  # the catalogue's check value of CRC-16/CCITT-FALSE
    '0x29b1'
    """
    return binascii.crc_hqx(data, crc)


def encode(kind: int, seq: int, payload: bytes) -> bytes:
    """One frame (see the module docstring).

    Parameters
    ----------
    kind : int
        :data:`COMMAND`, :data:`ZERO`, :data:`HELLO` or :data:`SAMPLE`.
    seq : int
        The sequence number (taken modulo 2^16).
    payload : bytes
        At most 64 bytes.

    Returns
    -------
    bytes
        ``A5 5A | len | type | seq | payload | crc``.

    Examples
    --------
    >>> f = encode(ZERO, 7, b"")
    >>> f[:2].hex(), len(f), Parser().feed(f)[0].seq
    ('a55a', 8, 7)
    """
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = struct.pack("<BBH", len(payload), kind, seq & 0xFFFF) + payload
    return SYNC + body + struct.pack("<H", crc16(body))


@dataclass(frozen=True)
class Frame:
    """One valid frame.

    Parameters
    ----------
    kind : int
        Its type (:data:`SAMPLE`, ...).
    seq : int
        Its sequence number.
    payload : bytes
        Its payload.
    """

    kind: int
    seq: int
    payload: bytes


@dataclass
class Parser:
    """Incremental frame parser: feed bytes, get the valid frames; it counts what it rejects.

    Parameters
    ----------
    buf : bytearray
        Bytes received and not yet parsed.
    crc_errors, skipped_bytes, out_of_order, frames : int
        The counters: frames with a bad CRC, bytes skipped while hunting for the sync bytes, frames dropped for
        a sequence number not newer than the last of their kind, valid frames passed on.
    last_seq : dict
        The last sequence number passed on, by kind.
    order : bool
        Drop a frame whose sequence number is not newer than the last of its kind (the host's parser of
        samples); the firmware's side leaves that to its session rule.

    Examples
    --------
    >>> p = Parser()
    >>> good = encode(SAMPLE, 1, sample_payload(0, 0, 0, 0, 0, 0))
    >>> bad = bytearray(good); bad[7] ^= 1
    >>> [f.seq for f in p.feed(bytes(bad) + good + good)], p.crc_errors, p.out_of_order
    ([1], 1, 1)
    """

    buf: bytearray = field(default_factory=bytearray)
    crc_errors: int = 0
    skipped_bytes: int = 0
    out_of_order: int = 0
    frames: int = 0
    last_seq: dict[int, int] = field(default_factory=dict)
    order: bool = True

    def feed(self, data: bytes) -> list[Frame]:
        """Parse ``data`` after what was fed before.

        Parameters
        ----------
        data : bytes
            The next bytes of the stream (any chunking).

        Returns
        -------
        list of Frame
            The valid frames completed by ``data``, in order.
        """
        self.buf += data
        out: list[Frame] = []
        while True:
            i = self.buf.find(SYNC)
            if i < 0:
                keep = 1 if self.buf[-1:] == SYNC[:1] else 0
                self.skipped_bytes += len(self.buf) - keep
                del self.buf[: len(self.buf) - keep]
                return out
            if i:
                self.skipped_bytes += i
                del self.buf[:i]
            if len(self.buf) < 6:
                return out
            n = self.buf[2]
            if n > MAX_PAYLOAD:  # not a frame: skip this sync pair
                self.skipped_bytes += 2
                del self.buf[:2]
                continue
            end = 2 + 4 + n + 2
            if len(self.buf) < end:
                return out
            body = bytes(self.buf[2 : end - 2])
            (crc,) = struct.unpack("<H", self.buf[end - 2 : end])
            if crc != binascii.crc_hqx(body, 0xFFFF):
                self.crc_errors += 1
                self.skipped_bytes += 2
                del self.buf[:2]
                continue
            del self.buf[:end]
            kind, seq = body[1], struct.unpack("<H", body[2:4])[0]
            last = self.last_seq.get(kind)
            if self.order and last is not None and (((seq - last) & 0xFFFF) >= 0x8000 or last == seq):
                self.out_of_order += 1
                continue
            self.last_seq[kind] = seq
            self.frames += 1
            out.append(Frame(kind, seq, body[4:]))

    def counters(self) -> dict[str, int]:
        """The counters.

        Returns
        -------
        dict
            ``frames``, ``crc_errors``, ``skipped_bytes``, ``out_of_order``.
        """
        return {
            "frames": self.frames,
            "crc_errors": self.crc_errors,
            "skipped_bytes": self.skipped_bytes,
            "out_of_order": self.out_of_order,
        }


def sample_payload(
    t_us: int, arm: int, pen: int, current_ma: int, status: int, cmd_seq: int, session: int = 0
) -> bytes:
    """A :data:`SAMPLE`'s payload.

    Parameters
    ----------
    t_us : int
        The firmware's time [us] (modulo 2^32).
    arm, pen : int
        The encoders' counts since the last ZERO.
    current_ma : int
        The motor current [mA] (clipped to 16 bits).
    status : int
        The firmware's :data:`STATUS` bits.
    cmd_seq : int
        The sequence number of the last command applied (the echo).
    session : int
        The session id.

    Returns
    -------
    bytes
        18 bytes.

    Examples
    --------
    >>> parse_sample(sample_payload(5, -3, 4, 99999, 1, 70000, 9))
    (5, -3, 4, 32767, 1, 4464, 9)
    """
    return _SAMPLE.pack(t_us & 0xFFFFFFFF, arm, pen, max(-32768, min(32767, current_ma)), status, cmd_seq & 0xFFFF,
                        session & 0xFFFF)  # fmt: skip


def parse_sample(payload: bytes) -> tuple[int, int, int, int, int, int, int]:
    """A :data:`SAMPLE`'s fields.

    Parameters
    ----------
    payload : bytes
        The payload (:func:`sample_payload`).

    Returns
    -------
    tuple of int
        ``(t_us, arm counts, pendulum counts, current mA, status, last command seq, session id)``.
    """
    return _SAMPLE.unpack(payload)


def hello_payload(session: int) -> bytes:
    """A :data:`HELLO`'s payload.

    Parameters
    ----------
    session : int
        The session id (1..65535).

    Returns
    -------
    bytes
        The id as a little-endian u16.
    """
    return struct.pack("<H", session & 0xFFFF)


def command_payload(mode: int, value: int, enable: bool) -> bytes:
    """A :data:`COMMAND`'s payload.

    Parameters
    ----------
    mode : int
        One of :data:`MODES` (current: ``value`` in mA).
    value : int
        The command (clipped to +-32767).
    enable : bool
        The amplifier's enable.

    Returns
    -------
    bytes
        4 bytes.

    Examples
    --------
    >>> parse_command(command_payload(MODES["current"], -40000, True))
    (1, -32767, True)
    """
    return _COMMAND.pack(mode, max(-32767, min(32767, value)), 1 if enable else 0)


def parse_command(payload: bytes) -> tuple[int, int, bool]:
    """A :data:`COMMAND`'s fields.

    Parameters
    ----------
    payload : bytes
        The payload (:func:`command_payload`).

    Returns
    -------
    tuple
        ``(mode, value, enable)``.
    """
    mode, value, flags = _COMMAND.unpack(payload)
    return mode, value, bool(flags & 1)
