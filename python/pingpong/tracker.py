"""Client side of the pingpong tracker protocol (version 1): run a Python tracker inside
`pingpong batch` (the closed loop) and `pingpong stare` (STARE evaluation).

Subclass :class:`Tracker`, implement ``init`` and ``track``, and call :func:`serve`::

    import pingpong.tracker as pt

    class MyTracker(pt.Tracker):
        name = "my-tracker"
        def init(self, window):            # window.box is the box to start from
            ...
        def track(self, window):           # window.box is the last output (None: lost)
            return pt.Box(x, y, w, h)      # or None (not found), or (box, (vx, vy)) in px/s

    pt.serve(MyTracker())

pingpong starts the program, sends a HELLO with the cameras, then one request per tracking
call and waits for its answer; the latency it charges is the measured round trip (times a
multiplier) or a declared profile. Anything printed goes to stderr: stdout carries the
protocol. An exception is reported to pingpong as an ERROR and ends the run. The wire format
is specified in docs/tracker-protocol.md. Needs numpy only.
"""

from __future__ import annotations

import json
import struct
import sys
import traceback
from dataclasses import dataclass
from typing import BinaryIO, Optional, Sequence, Tuple, Union

import numpy as np

VERSION = 1
MAGIC = b"PPTR"
HELLO, INIT, TRACK, BYE, ERROR = 1, 2, 3, 4, 127
WINDOW_HEADER = 56
_HEADER = struct.Struct("<BBBBIqq4d")  # kind, camera, flags, reserved, n, from_us, to_us, box
_ANSWER = struct.Struct("<IBB6x6d")  # length, kind TRACK, flags, reserved, box, velocity
assert _HEADER.size == WINDOW_HEADER and _ANSWER.size == 4 + 56


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in pixels: top-left corner (x, y), width w and height h."""

    x: float
    y: float
    w: float
    h: float

    @property
    def center(self) -> Tuple[float, float]:
        return (self.x + self.w / 2.0, self.y + self.h / 2.0)

    @staticmethod
    def from_center(cx: float, cy: float, w: float, h: float) -> "Box":
        return Box(cx - w / 2.0, cy - h / 2.0, w, h)


@dataclass(frozen=True)
class Camera:
    id: int
    width: int
    height: int


@dataclass
class Window:
    """One sampled window of one camera: the events with from_us <= t_us <= to_us.

    Event arrays are numpy views of the received bytes (read-only): ``t`` int64 microseconds,
    ``x``/``y`` uint16 pixels, ``p`` uint8 (1 = ON, 0 = OFF). An event at pixel (x, y) covers
    [x, x+1) x [y, y+1) in the box coordinates.
    """

    camera: int
    from_us: int
    to_us: int
    box: Optional[Box]
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    p: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


Answer = Union[None, Box, Tuple[Optional[Box], Optional[Tuple[float, float]]]]


class Tracker:
    """Base class: one instance serves every camera (``window.camera`` tells which)."""

    name = "python-tracker"

    def hello(self, cameras: Sequence[Camera], window_us: int) -> None:
        """Called once before any window, with the cameras and the sampling window W."""

    def init(self, window: Window) -> None:
        """Start (again) on ``window.box`` with the events of ``window``."""

    def track(self, window: Window) -> Answer:
        """Return the new box (None if not found), optionally with its centre's velocity."""
        raise NotImplementedError


class ProtocolError(Exception):
    pass


def _read_exact(stream: BinaryIO, n: int) -> Optional[bytes]:
    data = stream.read(n)
    if not data:
        return None
    while len(data) < n:  # a pipe may return short reads
        more = stream.read(n - len(data))
        if not more:
            raise ProtocolError(f"stream ended inside a frame ({len(data)} of {n} bytes)")
        data += more
    return data


def read_frame(stream: BinaryIO) -> Optional[bytes]:
    """One frame body, or None at the end of the stream."""
    head = _read_exact(stream, 4)
    if head is None:
        return None
    (n,) = struct.unpack("<I", head)
    if n == 0:
        raise ProtocolError("empty frame")
    body = _read_exact(stream, n)
    if body is None:
        raise ProtocolError("stream ended after a frame length")
    return body


def write_frame(stream: BinaryIO, body: bytes) -> None:
    stream.write(struct.pack("<I", len(body)) + body)
    stream.flush()


def hello_body(info: dict) -> bytes:
    return bytes([HELLO]) + MAGIC + struct.pack("<HH", VERSION, 0) + json.dumps(info).encode()


def decode_hello(body: bytes) -> dict:
    if len(body) < 9 or body[0] != HELLO or body[1:5] != MAGIC:
        raise ProtocolError("not a pingpong HELLO")
    (version,) = struct.unpack_from("<H", body, 5)
    if version != VERSION:
        raise ProtocolError(f"pingpong speaks protocol version {version}; this client speaks {VERSION}")
    return json.loads(body[9:].decode())


def decode_window(body: bytes) -> Window:
    kind, camera, flags, _, n, from_us, to_us, bx, by, bw, bh = _HEADER.unpack_from(body, 0)
    if len(body) != WINDOW_HEADER + 13 * n:
        raise ProtocolError(f"window declares {n} events but has {len(body)} bytes")
    off = WINDOW_HEADER
    t = np.frombuffer(body, dtype="<i8", count=n, offset=off)
    x = np.frombuffer(body, dtype="<u2", count=n, offset=off + 8 * n)
    y = np.frombuffer(body, dtype="<u2", count=n, offset=off + 10 * n)
    p = np.frombuffer(body, dtype="u1", count=n, offset=off + 12 * n)
    box = Box(bx, by, bw, bh) if flags & 1 else None
    return Window(camera, from_us, to_us, box, t, x, y, p)


def encode_window(kind: int, camera: int, from_us: int, to_us: int, box: Optional[Box], t, x, y, p) -> bytes:
    """The product side's request (for tests and replaying recorded windows)."""
    b = box or Box(0.0, 0.0, 0.0, 0.0)
    n = len(t)
    head = _HEADER.pack(kind, camera, 1 if box else 0, 0, n, from_us, to_us, b.x, b.y, b.w, b.h)
    arrays = [np.asarray(t, "<i8"), np.asarray(x, "<u2"), np.asarray(y, "<u2"), np.asarray(p, "u1")]
    return head + b"".join(a.tobytes() for a in arrays)


def encode_answer(answer: Answer) -> bytes:
    """A TRACK reply frame (length prefix included)."""
    box, vel = (answer if isinstance(answer, tuple) else (answer, None))
    if box is not None and not isinstance(box, Box):
        box = Box(*box)
    flags = (1 if box is not None else 0) | (2 if vel is not None else 0)
    b = box or Box(0.0, 0.0, 0.0, 0.0)
    v = vel or (0.0, 0.0)
    return _ANSWER.pack(56, TRACK, flags, b.x, b.y, b.w, b.h, float(v[0]), float(v[1]))


def serve(tracker: Tracker, stdin: Optional[BinaryIO] = None, stdout: Optional[BinaryIO] = None) -> int:
    """Answers pingpong's requests until BYE or the end of input; returns the exit code.

    While it runs, ``print`` goes to stderr so that stdout carries only the protocol.
    """
    inp = stdin or sys.stdin.buffer
    out = stdout or sys.stdout.buffer
    saved, sys.stdout = sys.stdout, sys.stderr
    try:
        body = read_frame(inp)
        if body is None:
            return 0
        info = decode_hello(body)
        cams = [Camera(c["id"], c["width"], c["height"]) for c in info.get("cameras", [])]
        tracker.hello(cams, int(info.get("window_us", 0)))
        write_frame(out, hello_body({"name": tracker.name}))
        while True:
            body = read_frame(inp)
            if body is None or body[0] == BYE:
                return 0
            if body[0] not in (INIT, TRACK):
                raise ProtocolError(f"unknown message kind {body[0]}")
            w = decode_window(body)
            try:
                if body[0] == INIT:
                    tracker.init(w)
                    write_frame(out, bytes([INIT]))
                else:
                    frame = encode_answer(tracker.track(w))
                    out.write(frame)
                    out.flush()
            except Exception:
                write_frame(out, bytes([ERROR]) + traceback.format_exc().encode())
                return 1
    except (ProtocolError, BrokenPipeError) as e:
        print(f"pingpong.tracker: {e}", file=sys.stderr)
        return 1
    finally:
        sys.stdout = saved
