"""The LCM interface's parts against independent truth: checked channels fuzzed with
malformed / truncated / oversized / out-of-order messages, the position commander's safety
rules, the capture-time reference (a ramp delayed by a known age)."""

import itertools
import math

import numpy as np
import pytest
from drake import lcmt_iiwa_status, lcmt_image, lcmt_image_array
from hypothesis import example, given
from hypothesis import strategies as st
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from nfvs_drake.robot.iiwa_model import add_iiwa, joint_limits
from nfvs_drake.systems import IiwaPositionCommander, LcmInbox, ReferenceAtCapture
from nfvs_drake.systems.iiwa_position_commander import MODES, REASONS, CommanderMode, HoldReason
from nfvs_drake.systems.lcm_inbox import LINK, LINK_FIELDS, Pause
from nfvs_drake.systems.lcm_messages import (
    MALFORMED,
    NOT_FINITE,
    OUT_OF_ORDER,
    OVERSIZED,
    TRUNCATED,
    WRONG_SHAPE,
    CheckedChannel,
    Rejected,
    check_image_array,
    check_status,
    decode_status,
)
from nfvs_drake.systems.message_bus import MessageBus


def status_bytes(utime=1000, q=None, num_joints=7) -> bytes:
    m = lcmt_iiwa_status()
    m.utime, m.num_joints = utime, num_joints
    q = list(np.linspace(-0.5, 0.5, num_joints) if q is None else q)
    for name in ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                 "joint_position_ipo", "joint_torque_measured", "joint_torque_commanded", "joint_torque_external"):
        setattr(m, name, list(q) if name != "joint_velocity_estimated" else [0.0] * num_joints)
    return m.encode()


def image_bytes(width=8, height=4, utime=5, channels=4, size=None) -> bytes:
    im = lcmt_image()
    im.header.utime = utime
    im.width, im.height, im.row_stride = width, height, width * channels
    im.pixel_format = lcmt_image.PIXEL_FORMAT_RGBA if channels == 4 else lcmt_image.PIXEL_FORMAT_RGB
    im.channel_type = lcmt_image.CHANNEL_TYPE_UINT8
    im.compression_method = lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED
    im.data = bytes(width * height * channels) if size is None else bytes(size)
    im.size = len(im.data)
    im.bigendian = False
    m = lcmt_image_array()
    m.header.utime = utime
    m.num_images, m.images = 1, [im]
    return m.encode()


def test_valid_messages_pass_and_each_defect_has_its_reason():
    assert check_status(status_bytes()).num_joints == 7
    assert check_image_array(image_bytes(), 8, 4, 10_000).images[0].width == 8
    cases = [
        (lambda: check_status(status_bytes()[:-9]), TRUNCATED),
        (lambda: check_status(b"\x00" * 8 + status_bytes()[8:]), MALFORMED),  # wrong fingerprint
        (lambda: check_status(status_bytes() + bytes(5000)), OVERSIZED),
        (lambda: check_status(status_bytes(num_joints=6)), WRONG_SHAPE),
        (lambda: check_status(status_bytes(q=[0.0] * 6 + [math.nan])), NOT_FINITE),
        (lambda: check_image_array(image_bytes(width=9), 8, 4, 10_000), WRONG_SHAPE),
        (lambda: check_image_array(image_bytes(), 8, 4, 100), OVERSIZED),
        (lambda: check_image_array(image_bytes(size=10), 8, 4, 10_000), TRUNCATED),
        (lambda: check_image_array(image_bytes()[:-20], 8, 4, 10_000), TRUNCATED),
    ]
    for check, reason in cases:
        with pytest.raises(Rejected) as err:
            check()
        assert err.value.reason == reason, (reason, str(err.value))


_STATUS_NAMES = ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                 "joint_position_ipo", "joint_torque_measured", "joint_torque_commanded", "joint_torque_external")


def _decodes_alike(data: bytes) -> bool:
    """decode_status and the generated lcmt_iiwa_status.decode: the same fields, bit for bit and
    of the same types, or both fail."""
    try:
        lcm = lcmt_iiwa_status.decode(data)
    except Exception:
        with pytest.raises(Rejected):
            decode_status(data)
        return True
    mine = decode_status(data)
    assert (mine.utime, mine.num_joints) == (lcm.utime, lcm.num_joints)
    for name in _STATUS_NAMES:
        assert np.asarray(getattr(mine, name)).tobytes() == np.asarray(getattr(lcm, name), dtype=float).tobytes()
        assert type(getattr(mine, name)) is type(getattr(lcm, name))
    return True


@given(st.integers(-2**63, 2**63 - 1), st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64),
                                               min_size=49, max_size=49), st.integers(1, 9), st.integers(0, 16))
@example(0, [0.0] * 48 + [-0.0], 7, 0)
def test_the_status_decoder_gives_lcms_fields(utime, values, num_joints, trailing):
    """decode_status (one precompiled unpack for the driver's 7 joints) against the generated
    decoder: the same fields for any values, another joint count, trailing bytes, a joint count
    field that disagrees with the length, a truncated message or a wrong fingerprint."""
    m = lcmt_iiwa_status()
    m.utime, m.num_joints = utime, num_joints
    for k, name in enumerate(_STATUS_NAMES):
        setattr(m, name, [values[(7 * k + j) % 49] for j in range(num_joints)])
    data = m.encode() + bytes(trailing)
    assert _decodes_alike(data)
    assert decode_status(m.encode()).encode() == m.encode()
    tampered = data[:16] + (6).to_bytes(4, "big", signed=True) + data[20:]  # the field says 6 joints
    for other in (tampered, data[:-9 - trailing], b"\x00" * 8 + data[8:]):
        assert _decodes_alike(other)


class _TickingPeer:  # a lockstep clock that moves 1 ms at each reading
    def __init__(self):
        self._ticks = itertools.count()

    def time(self):
        return 0.001 * next(self._ticks)


def _channel():
    bus = MessageBus(DrakeLcm("memq://"), period_s=0.005, peer=_TickingPeer())
    channel = CheckedChannel(bus, "IIWA_STATUS", check_status, lambda m: m.utime)
    return bus, channel


@given(st.lists(st.one_of(
    st.binary(max_size=600),  # garbage
    st.tuples(st.integers(1, 10_000), st.integers(0, 483)).map(lambda a: status_bytes(a[0])[:a[1]]),  # truncated
    st.tuples(st.integers(1, 10_000), st.integers(0, 483), st.integers(0, 255)).map(  # one byte flipped
        lambda a: status_bytes(a[0])[:a[1]] + bytes([a[2]]) + status_bytes(a[0])[a[1] + 1:]),
    st.integers(1, 10_000).map(status_bytes),  # valid, in any order
), max_size=40))
@example([status_bytes(50), status_bytes(40), status_bytes(50), b"", b"\xff" * 5000])
def test_fuzzed_status_channel_never_raises_and_accepts_only_newer_valid_messages(messages):
    bus, channel = _channel()
    newest = -1
    for data in messages:
        bus.publish("IIWA_STATUS", data)
        bus.drain()
        try:
            utime = check_status(data).utime
        except Rejected:
            continue
        if utime > newest:
            newest = utime
    counts = channel.counts()
    assert counts["accepted"] + sum(v for k, v in counts.items() if k != "accepted") == len(messages)
    assert (channel.latest.utime if channel.latest else -1) == newest
    assert all(v >= 0 for v in counts.values())


def test_out_of_order_and_duplicate_statuses_are_dropped():
    bus, channel = _channel()
    for utime in (10, 30, 20, 30, 40):
        bus.publish("IIWA_STATUS", status_bytes(utime))
    bus.drain()
    assert channel.latest.utime == 40 and channel.counts()["accepted"] == 3
    assert channel.counts()[OUT_OF_ORDER] == 2


# ---- the position commander ----------------------------------------------------------------

class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _commander(**kw):
    plant = MultibodyPlant(0.0)
    arm = add_iiwa(plant)
    plant.Finalize()
    limits = joint_limits(plant, arm.model)
    clock = Clock()
    args = dict(period_s=0.005, clock=clock, start_guard_s=0.3, status_timeout_s=0.015, image_timeout_s=0.1,
                acceleration_limit=10.0, velocity_fraction=0.95)
    args.update(kw)
    c = IiwaPositionCommander(plant, arm.camera_frame, limits, **args)
    return c, clock, limits


def _link(status_at, image_at, latched, first=0.0, count=1):
    v = np.full(len(LINK_FIELDS), -1.0)
    v[LINK["latched_at"]], v[LINK["status_received_at"]], v[LINK["status_count"]] = latched, status_at, count
    v[LINK["image_received_at"]], v[LINK["image_count"]], v[LINK["first_status_at"]] = image_at, count, first
    return v


def _tick(c, context, clock, t, link, q_meas, twist):
    clock.now = t
    context.SetTime(t)
    c.GetInputPort("link").FixValue(context, link)
    c.GetInputPort("position_measured").FixValue(context, q_meas)
    c.GetInputPort("camera_twist").FixValue(context, twist)
    context.SetDiscreteState(c.EvalUniquePeriodicDiscreteUpdate(context).Clone())
    return c.state(context)


def test_commander_start_guard_first_command_limits_and_watchdogs():
    c, clock, limits = _commander()
    ctx = c.CreateDefaultContext()
    q0 = np.array([0.1, 0.5, 0.0, -1.2, 0.3, 1.0, 0.2])
    twist = np.array([0.05, -0.03, 0.02, 0.2, -0.1, 0.3])
    # No status: nothing is commanded.
    x = _tick(c, ctx, clock, 0.0, _link(-1, -1, 0.0, count=0), q0, twist)
    assert x["mode"] == CommanderMode.WAITING and c.GetOutputPort("publish").Eval(ctx)[0] == 0
    # Statuses within the start guard: still no command.
    t = 0.0
    while t < 0.29:
        t += 0.005
        x = _tick(c, ctx, clock, t, _link(t, t, t), q0, twist)
        assert x["mode"] == CommanderMode.START_GUARD and c.GetOutputPort("publish").Eval(ctx)[0] == 0
    # The guard ends: the first command is exactly the measured position.
    t += 0.015
    x = _tick(c, ctx, clock, t, _link(t, t, t), q0, twist)
    assert x["mode"] == CommanderMode.RUNNING and np.array_equal(c.GetOutputPort("position").Eval(ctx), q0)
    # Running: every command inside the limits and within reach of the measured position.
    reach = limits.velocity_radps * 0.005 * 2.0
    q_meas = q0.copy()
    for _ in range(400):
        t += 0.005
        x = _tick(c, ctx, clock, t, _link(t, t, t), q_meas, twist)
        q = c.GetOutputPort("position").Eval(ctx)
        assert np.all(np.abs(q - q_meas) <= reach + 1e-12)
        assert np.all(q >= limits.lower_rad) and np.all(q <= limits.upper_rad)
        q_meas = q_meas + 0.6 * (q - q_meas)  # an arm that lags its command
    assert x["mode"] == CommanderMode.RUNNING
    # The groups an update leaves alone keep their values (each update writes only what changes).
    assert x["first_status_at"][0] == 0.0 and x["ticks"][0] == 400 and x["last_at"][0] == t
    # The status stops: hold at the last measured position, reason status_timeout.
    last = t
    t += 0.005
    _tick(c, ctx, clock, t, _link(last, t, t), q_meas, twist)
    t += 0.015
    x = _tick(c, ctx, clock, t, _link(last, t, t), q_meas, twist)
    assert x["mode"] == CommanderMode.HOLDING and x["hold_reason"] == HoldReason.STATUS_TIMEOUT
    assert np.array_equal(c.GetOutputPort("position").Eval(ctx), q_meas)
    # Holding stays holding whatever comes.
    x = _tick(c, ctx, clock, t + 1.0, _link(t + 1.0, t + 1.0, t + 1.0), q_meas + 0.1, twist)
    assert x["mode"] == CommanderMode.HOLDING and np.array_equal(c.GetOutputPort("position").Eval(ctx), q_meas)
    assert MODES.index(CommanderMode.HOLDING) == c.GetOutputPort("mode").Eval(ctx)[0]
    assert REASONS.index(HoldReason.STATUS_TIMEOUT) == c.GetOutputPort("hold_reason").Eval(ctx)[0]


@pytest.mark.parametrize("fault", ["image_timeout", "hold_request"])
def test_commander_holds_on_image_timeout_and_on_request(fault):
    c, clock, _ = _commander()
    ctx = c.CreateDefaultContext()
    q0 = np.array([0.1, 0.5, 0.0, -1.2, 0.3, 1.0, 0.2])
    twist = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.1])
    t = 0.0
    for _ in range(80):
        t += 0.005
        x = _tick(c, ctx, clock, t, _link(t, t, t), q0, twist)
    assert x["mode"] == CommanderMode.RUNNING
    if fault == "hold_request":
        c.request_hold()
        x = _tick(c, ctx, clock, t + 0.005, _link(t, t, t + 0.005), q0, twist)
        assert x["hold_reason"] == HoldReason.STOP_REQUESTED
    else:
        x = _tick(c, ctx, clock, t + 0.11, _link(t + 0.11, t, t + 0.11), q0, twist)
        assert x["hold_reason"] == HoldReason.IMAGE_TIMEOUT
    assert x["mode"] == CommanderMode.HOLDING and np.array_equal(c.GetOutputPort("position").Eval(ctx), q0)


def test_the_reach_clamp_scales_the_whole_step_and_never_pulls_the_command_back():
    """The geometry of the clamp (IiwaPositionCommander._scaled_step): the result is q + α (q_next
    − q) with α ∈ [0, 1] the largest share inside [min(lo, q), max(hi, q)] joint by joint — the
    step's direction kept, a joint already beyond the box never moved farther out nor pulled back."""
    rng = np.random.default_rng(17)
    for _ in range(2000):
        q, q_meas = rng.normal(size=7), rng.normal(size=7)
        reach = rng.uniform(0.01, 0.5)
        q = q_meas + rng.uniform(-1.5, 1.5, size=7) * reach  # some joints beyond the box (a late status)
        q_next = q + rng.normal(size=7) * reach
        lo, hi = q_meas - reach, q_meas + reach
        out = IiwaPositionCommander._scaled_step(q, q_next, lo, hi)
        step = q_next - q
        alpha = float(np.dot(out - q, step) / np.dot(step, step))
        np.testing.assert_allclose(out, q + alpha * step, atol=1e-12)  # the same direction
        assert -1e-12 <= alpha <= 1 + 1e-12
        assert np.all(out <= np.maximum(hi, q) + 1e-12) and np.all(out >= np.minimum(lo, q) - 1e-12)
        if alpha < 1 - 1e-9:  # the largest share: some joint sits on its bound
            room = np.where(step > 0, np.maximum(hi, q) - out, out - np.minimum(lo, q))
            assert np.min(np.abs(room[step != 0])) <= 1e-9


def test_a_late_status_stops_the_command_instead_of_reversing_it():
    """Statuses that stop arriving fresh (the last one repeated, the arm farther along than it
    shows) while the commands go on: no joint's command goes back, and once the statuses are
    fresh again the motion continues in its direction (a joint-by-joint clip toward the stale
    measurement reversed the camera and lost the target in a rehearsal)."""
    c, clock, limits = _commander()
    ctx = c.CreateDefaultContext()
    q0 = np.array([0.1, 0.5, 0.0, -1.2, 0.3, 1.0, 0.2])
    twist = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.6])  # fast: the acceleration limit cannot stop it at once
    reach = limits.velocity_radps * 0.005 * 2.0
    t, q_meas, commands = 0.0, q0.copy(), []
    for k in range(200):
        t += 0.005
        if not 120 <= k < 130:  # ten late periods: the measurement does not move
            q_meas = c.GetOutputPort("position").Eval(ctx).copy() if k > 70 else q_meas
        _tick(c, ctx, clock, t, _link(t, t, t), q_meas, twist)
        commands.append(c.GetOutputPort("position").Eval(ctx).copy())
    assert c.state(ctx)["clamped"][0] > 0  # the clamp acted
    steps = np.diff(np.array(commands[75:]), axis=0)
    moving = np.abs(steps).max(axis=1) > 1e-9
    direction = np.sign(steps[moving][0])
    # every step that moves goes the way the arm was going (a stop is no reversal)
    assert np.all(steps[moving] * direction >= -1e-12)
    assert np.all(np.abs(np.array(commands[75:]) - np.array(commands[74:-1])) <= reach + 1e-12)


def test_reference_at_capture_is_the_input_at_the_capture_time():
    """A ramp u(t) = a + b t recorded every 5 ms: the value held for a frame latched at t
    with age τ is a + b (t − τ), exactly (linear interpolation of a linear signal)."""
    r = ReferenceAtCapture(2, 0.005, history_s=0.5)
    ctx = r.CreateDefaultContext()
    a, b = np.array([1.0, -2.0]), np.array([0.5, 3.0])
    stamp = -1.0
    for k in range(200):
        t = 0.005 * k
        ctx.SetTime(t)
        r.GetInputPort("u").FixValue(ctx, a + b * t)
        age = 0.0371 if k % 7 == 3 else 0.0
        if k % 7 == 3:
            stamp = t - age
        r.GetInputPort("frame_stamp").FixValue(ctx, [stamp])
        r.GetInputPort("capture_age").FixValue(ctx, [age])
        ctx.SetDiscreteState(r.EvalUniquePeriodicDiscreteUpdate(ctx).Clone())
        if k % 7 == 3 and k > 10:
            np.testing.assert_allclose(r.GetOutputPort("y").Eval(ctx), a + b * (t - 0.0371), rtol=0, atol=1e-12)


# ---- the inbox after a pause of this process -------------------------------------------------


class _ScriptedBus:
    """A bus whose drains are a script: (clock s, [(channel, bytes)]) each, in order."""

    def __init__(self, drains):
        self.drains, self.used, self.now, self._handlers = list(drains), 0, 0.0, {}

    def clock(self):
        return self.now

    def subscribe(self, channel, handler):
        self._handlers[channel] = handler

    def drain(self, timeout_ms=0):
        self.now, messages = self.drains[self.used]
        self.used += 1
        for channel, data in messages:
            self._handlers[channel](data)
        return len(messages)


def _latches(drains, n_latches):
    bus = _ScriptedBus(drains)
    inbox = LcmInbox(bus, "IIWA_STATUS", "IMAGES", 8, 4, 10_000, 0.005, look_again_s=0.015)
    simulator = Simulator(inbox)
    simulator.AdvanceTo(0.005 * (n_latches - 1) + 1e-4)  # the latches at 0, 5, … ms of the diagram's time
    link = inbox.GetOutputPort("link").Eval(simulator.get_context())
    return bus, inbox, link[LINK["latched_at"]] - link[LINK["status_received_at"]]


def test_a_latch_after_a_pause_of_this_process_gives_the_robot_the_watchdogs_time():
    S = "IIWA_STATUS"
    on_time = [(0.000, [(S, status_bytes(1))]), (0.005, [(S, status_bytes(2))])]
    # paused 35 ms (the host's doing: the robot was paused too); its next status comes 12 ms later
    # (a robot answers 10-16 ms after a pause), an image before it
    bus, inbox, age = _latches(on_time + [(0.040, []), (0.046, [("IMAGES", b"junk")]), (0.052, [(S, status_bytes(3))])], 3)
    assert bus.used == 5 and age == 0.0
    assert inbox.stalls == [Pause(at_s=0.010, gap_s=pytest.approx(0.035), looked_again=True)]
    # the same pause, and the robot is really silent: the look ends after the watchdog's 15 ms,
    # the age (50 ms) is the silence, and the watchdog holds 15 ms later than it would have
    bus, inbox, age = _latches(on_time + [(0.040, []), (0.050, []), (0.0551, [])], 3)
    assert bus.used == 5 and age == pytest.approx(0.0501) and [p.looked_again for p in inbox.stalls] == [True]
    # the same pause with the robot's status already waiting: recorded as a pause, nothing waited for
    bus, inbox, age = _latches(on_time + [(0.040, [(S, status_bytes(3))])], 3)
    assert bus.used == 3 and age == 0.0
    assert inbox.stalls == [Pause(at_s=0.010, gap_s=pytest.approx(0.035), looked_again=False)]
    # on time, the robot silent: one drain per latch, nothing waited for (the watchdogs as ever)
    bus, inbox, age = _latches(on_time + [(0.010, []), (0.015, []), (0.020, [])], 5)
    assert bus.used == 5 and age == pytest.approx(0.015) and inbox.stalls == []
