"""The LCM log writer and reader against Drake's own reader (DrakeLcm on LCM's log-file
provider), and the command encoding against Drake's IiwaCommandSender."""

import struct

import numpy as np
import pytest
from drake import lcmt_iiwa_command
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaCommandSender, IiwaControlMode
from pydrake.systems.lcm import _Serializer_

from nfvs_drake.systems.command_publisher import position_command
from nfvs_drake.systems.lcm_log import LcmLogError, LcmLogWriter, read_lcm_log

EVENTS = st.lists(st.tuples(st.sampled_from(["IIWA_STATUS", "DRAKE_RGBD_CAMERA_IMAGES", "NFVS_DRAIN", "A"]),
                            st.binary(max_size=3000), st.floats(0, 1e5, allow_nan=False)), min_size=1, max_size=30)


def _drake_reads(path):
    """Every event of ``path`` as Drake's reader dispatches it: (channel, bytes) in order."""
    lcm = DrakeLcm(f"file://{path}?mode=r&speed=0")
    got = []
    lcm.SubscribeAllChannels(lambda channel, data: got.append((channel, bytes(data))))
    idle = 0
    while idle < 3:  # the provider's thread feeds the queue; stop after three empty waits
        idle = idle + 1 if lcm.HandleSubscriptions(20) == 0 else 0
    return got


@settings(max_examples=20, deadline=None)
@given(EVENTS)
def test_the_log_reads_back_and_with_drakes_reader(tmp_path_factory, events):
    path = tmp_path_factory.mktemp("log") / "run.lcmlog"
    w = LcmLogWriter(path)
    for channel, data, t in events:
        w.write(channel, data, t)
    w.close()
    back = read_lcm_log(path)
    assert [(e.channel, e.data) for e in back] == [(c, d) for c, d, _ in events]
    assert [e.timestamp_us for e in back] == [int(round(t * 1e6)) for _, _, t in events]
    assert [e.number for e in back] == list(range(len(events)))
    assert _drake_reads(path) == [(c, d) for c, d, _ in events]


def test_a_log_cut_short_keeps_its_whole_events_and_garbage_is_refused(tmp_path):
    path = tmp_path / "run.lcmlog"
    w = LcmLogWriter(path)
    for k in range(5):
        w.write("IIWA_STATUS", bytes([k]) * 100, 0.005 * k)
    w.close()
    raw = path.read_bytes()
    path.write_bytes(raw[:-37])  # the writer killed within the last event
    assert [e.data[0] for e in read_lcm_log(path)] == [0, 1, 2, 3]
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(struct.pack(">I", 0x12345678) + raw)
    with pytest.raises(LcmLogError, match="not an LCM log"):
        read_lcm_log(bad)


@given(st.floats(0, 1e4, allow_nan=False), st.lists(st.floats(-3, 3, allow_nan=False), min_size=7, max_size=7))
@settings(max_examples=60, deadline=None)
def test_the_command_bytes_are_drakes_iiwa_command_senders(t, q):
    sender = IiwaCommandSender(7, IiwaControlMode.kPositionOnly)
    context = sender.CreateDefaultContext()
    context.SetTime(t)
    sender.get_position_input_port().FixValue(context, np.asarray(q))
    drake_bytes = bytes(_Serializer_[lcmt_iiwa_command]().Serialize(sender.get_output_port().EvalAbstract(context)))
    assert position_command(int(t * 1e6), q) == drake_bytes
