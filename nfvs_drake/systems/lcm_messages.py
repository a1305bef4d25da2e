"""Checked LCM channels: every message decoded and checked before anything uses it.

A robot driver, a camera driver or anything else on the bus can send a message that is
malformed (does not decode), truncated, oversized, of the wrong shape (joints, image size),
not finite, or older than one already accepted (out of order, or a duplicate). A
:class:`CheckedChannel` counts each such message under its reason and drops it; it never
raises into the LCM handler (which would end the run). The newest accepted message is
kept as bytes with the clock time it arrived, for :class:`~nfvs_drake.systems.lcm_inbox.LcmInbox`
to latch.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import struct

from drake import lcmt_iiwa_status, lcmt_image, lcmt_image_array

# Why a message was dropped (the keys of CheckedChannel.rejected).
MALFORMED = "malformed"  # does not decode (wrong fingerprint, bad content)
TRUNCATED = "truncated"  # shorter than its own fields say
OVERSIZED = "oversized"  # more bytes than the channel accepts
WRONG_SHAPE = "wrong_shape"  # joints, image size or pixel format differ from the scenario's
NOT_FINITE = "not_finite"  # NaN or infinite joint values
OUT_OF_ORDER = "out_of_order"  # utime not newer than the last accepted message's (late, or a duplicate)
REJECTION_REASONS = (MALFORMED, TRUNCATED, OVERSIZED, WRONG_SHAPE, NOT_FINITE, OUT_OF_ORDER)

STATUS_MAX_BYTES = 4096  # an lcmt_iiwa_status of 7 joints is 412 bytes

# An lcmt_iiwa_status of 7 joints as its generated code lays it out: the type's fingerprint,
# utime (int64), num_joints (int32), then its seven arrays of 7 doubles, big-endian.
_STATUS_FIELDS = ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                  "joint_position_ipo", "joint_torque_measured", "joint_torque_commanded", "joint_torque_external")
_STATUS_7 = struct.Struct(">8sqi" + "7d" * len(_STATUS_FIELDS))
_STATUS_FINGERPRINT = lcmt_iiwa_status._get_packed_fingerprint()

# lcmt_image formats LcmImageArrayToImages turns into a colour image (8-bit channels).
_COLOR_FORMATS = {lcmt_image.PIXEL_FORMAT_RGB: 3, lcmt_image.PIXEL_FORMAT_RGBA: 4}
_COMPRESSIONS = (lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED, lcmt_image.COMPRESSION_METHOD_ZLIB)


MAX_DRAIN = 10_000  # messages handled per drain at most (a flood must not stall the loop forever)


def drain(lcm, timeout_ms: int = 0) -> int:
    """Handle every message waiting on ``lcm``; returns how many. ``timeout_ms`` > 0: wait
    that long for the first one. (On memq:// every published message waits; on udpm://
    DrakeLcm keeps only the OLDEST waiting message per channel and drops the later ones —
    measured with pydrake 1.51.1 — so a subscriber must poll at least as often as the
    messages come, as LcmInbox does every control period.)"""
    handled = lcm.HandleSubscriptions(timeout_ms)
    total = handled
    while handled > 0 and total < MAX_DRAIN:
        handled = lcm.HandleSubscriptions(0)
        total += handled
    return total


class Rejected(Exception):
    """A message failed a check; ``reason`` is one of REJECTION_REASONS."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


def decode(lcm_type, data: bytes):
    """``lcm_type.decode(data)``, its failures as :class:`Rejected`."""
    try:
        return lcm_type.decode(data)
    except struct.error as err:
        raise Rejected(TRUNCATED, str(err)) from None
    except (ValueError, TypeError, IndexError, KeyError, OverflowError, UnicodeDecodeError, MemoryError) as err:
        raise Rejected(MALFORMED, f"{type(err).__name__}: {err}") from None


def decode_status(data: bytes) -> lcmt_iiwa_status:
    """``decode(lcmt_iiwa_status, data)``: a message of exactly 7 joints, the driver's every
    message, by one precompiled unpack into the same fields (tuples of the same floats);
    anything else by the generated decoder, with its failures."""
    if len(data) == _STATUS_7.size and data[:8] == _STATUS_FINGERPRINT:
        values = _STATUS_7.unpack(data)
        if values[2] == 7:
            msg = lcmt_iiwa_status()
            msg.utime, msg.num_joints = values[1], 7
            for k, name in enumerate(_STATUS_FIELDS):
                setattr(msg, name, values[3 + 7 * k:10 + 7 * k])
            return msg
    return decode(lcmt_iiwa_status, data)


def check_status(data: bytes, num_joints: int = 7) -> lcmt_iiwa_status:
    """A decoded lcmt_iiwa_status of ``num_joints`` finite joints, else :class:`Rejected`."""
    if len(data) > STATUS_MAX_BYTES:
        raise Rejected(OVERSIZED, f"{len(data)} bytes > {STATUS_MAX_BYTES}")
    msg = decode_status(data)
    if msg.num_joints != num_joints:
        raise Rejected(WRONG_SHAPE, f"num_joints {msg.num_joints}, expected {num_joints}")
    values = (*msg.joint_position_measured, *msg.joint_velocity_estimated, *msg.joint_position_commanded)
    if not all(map(math.isfinite, values)):
        raise Rejected(NOT_FINITE, "a joint position or velocity is not finite")
    return msg


def check_image_array(data: bytes, width: int, height: int, max_bytes: int) -> lcmt_image_array:
    """A decoded lcmt_image_array whose first image is an 8-bit RGB or RGBA image of ``width`` ×
    ``height`` px with consistent sizes, else :class:`Rejected`."""
    if len(data) > max_bytes:
        raise Rejected(OVERSIZED, f"{len(data)} bytes > {max_bytes} (hardware.max_image_bytes)")
    msg = decode(lcmt_image_array, data)
    if msg.num_images < 1:
        raise Rejected(WRONG_SHAPE, "no image in the array")
    image = msg.images[0]
    if (image.width, image.height) != (width, height):
        raise Rejected(WRONG_SHAPE, f"image {image.width} x {image.height} px, the camera is {width} x {height}")
    channels = _COLOR_FORMATS.get(image.pixel_format)
    if channels is None or image.channel_type != lcmt_image.CHANNEL_TYPE_UINT8:
        raise Rejected(WRONG_SHAPE, f"pixel format {image.pixel_format} / channel type {image.channel_type} is "
                                    "not an 8-bit RGB or RGBA image")
    if image.compression_method not in _COMPRESSIONS:
        raise Rejected(WRONG_SHAPE, f"compression method {image.compression_method} (none or zlib expected)")
    if image.size != len(image.data):
        raise Rejected(TRUNCATED, f"image size field {image.size} != {len(image.data)} data bytes")
    if image.compression_method == lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED and (
            image.row_stride < width * channels or image.size < image.row_stride * height):
        raise Rejected(TRUNCATED, f"{image.size} bytes for {height} rows of stride {image.row_stride}")
    return msg


@dataclasses.dataclass
class Accepted:
    """The newest accepted message of a channel."""

    data: bytes
    message: object  # the decoded Python LCM message
    utime: int  # its header utime, µs of the sender's clock
    received_at: float  # clock time when it arrived, s
    count: int  # accepted messages so far, this one included


class CheckedChannel:
    """Subscribes to ``channel`` on ``bus`` (a :class:`~nfvs_drake.systems.message_bus.MessageBus`,
    or anything with its ``subscribe(channel, handler)`` and ``clock()``: each message is
    stamped with ``bus.clock()`` when handled); ``check(bytes)`` decodes and checks each message
    (raising :class:`Rejected`), ``utime_of(message)`` gives its time stamp. Keeps the
    newest accepted message (:attr:`latest`), counts the rejected ones by reason
    (:attr:`rejected`) and calls ``on_accept(accepted)`` for each accepted one."""

    def __init__(self, bus, channel: str, check, utime_of, on_accept=None):
        self.channel = channel
        self._check, self._utime_of, self._clock, self._on_accept = check, utime_of, bus.clock, on_accept
        self.latest: Accepted | None = None
        self.first_received_at: float | None = None  # clock time of the first accepted message, s
        self.accepted = 0
        self.rejected: collections.Counter = collections.Counter()
        self.last_rejection: str = ""
        bus.subscribe(channel, self._handle)

    def _handle(self, data: bytes) -> None:
        now = self._clock()
        try:
            message = self._check(bytes(data))
            utime = int(self._utime_of(message))
            if self.latest is not None and utime <= self.latest.utime:
                raise Rejected(OUT_OF_ORDER, f"utime {utime} not after {self.latest.utime}")
        except Rejected as err:
            self.rejected[err.reason] += 1
            self.last_rejection = f"{err.reason}: {err}"
            return
        except Exception as err:  # a check that did not foresee this input: still never a crash
            self.rejected[MALFORMED] += 1
            self.last_rejection = f"{MALFORMED}: {type(err).__name__}: {err}"
            return
        self.accepted += 1
        if self.first_received_at is None:
            self.first_received_at = now
        self.latest = Accepted(data=bytes(data), message=message, utime=utime, received_at=now, count=self.accepted)
        if self._on_accept is not None:
            self._on_accept(self.latest)

    def counts(self) -> dict:
        """{"accepted": n, reason: n, ...} with every reason (0 where none)."""
        return {"accepted": self.accepted, **{r: int(self.rejected.get(r, 0)) for r in REJECTION_REASONS}}


__all__ = ["Accepted", "CheckedChannel", "REJECTION_REASONS", "Rejected", "check_image_array", "check_status",
           "decode", "decode_status", "drain"]
