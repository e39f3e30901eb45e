"""Direct decoding of the multi-array messages (squeal_ros.bags.cdr) against rosbags' deserialiser."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from squeal_ros.bags import BagReader, BagWriter
from squeal_ros.bags.cdr import MULTI_ARRAY_TYPES, decode_multi_array, fast_decoder

TS = get_typestore(Stores.ROS2_JAZZY)
F32 = 'std_msgs/msg/Float32MultiArray'
F64 = 'std_msgs/msg/Float64MultiArray'


def multi_array(msgtype: str, data: np.ndarray, dims: list[tuple[str, int, int]], data_offset: int = 0):
    t = TS.types
    layout = t['std_msgs/msg/MultiArrayLayout'](
        dim=[t['std_msgs/msg/MultiArrayDimension'](label=label, size=size, stride=stride)
             for label, size, stride in dims], data_offset=data_offset)
    return t[msgtype](layout=layout, data=data)


def assert_same(fast, slow) -> None:
    assert type(fast) is type(slow)
    assert type(fast.layout) is type(slow.layout)
    assert [(type(d), d.label, d.size, d.stride) for d in fast.layout.dim] == \
        [(type(d), d.label, d.size, d.stride) for d in slow.layout.dim]
    assert fast.layout.data_offset == slow.layout.data_offset
    assert fast.data.dtype == slow.data.dtype and fast.data.shape == slow.data.shape
    assert fast.data.dtype.isnative
    np.testing.assert_array_equal(fast.data, slow.data)   # NaN equal to NaN
    assert fast.data.tobytes() == slow.data.tobytes()      # bit for bit (NaN payloads, -0.0)


# Labels of odd and even lengths: the size after a label is padded to 4 bytes from wherever it ends.
DIMS = [
    [],
    [('samples', 7, 7)],
    [('rows', 3, 6), ('frequency_hz,level_db', 2, 2)],
    [('', 2, 2), ('a', 1, 1), ('ab', 1, 1), ('abc', 1, 1), ('abcd', 1, 1)],
    [('ü-Unicode µ', 5, 5)],
]


@pytest.mark.parametrize('msgtype', sorted(MULTI_ARRAY_TYPES))
@pytest.mark.parametrize('dims', DIMS, ids=lambda d: f'{len(d)}dims')
@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('n', [0, 1, 7])
def test_direct_decode_equals_rosbags(msgtype, dims, little_endian, n):
    dtype = np.dtype(MULTI_ARRAY_TYPES[msgtype])
    values = np.array([1.5, -0.0, np.nan, np.inf, -np.inf, 3e-40, 12345.678][:n], dtype=dtype)
    for data_offset in (0, 3):
        raw = bytes(TS.serialize_cdr(multi_array(msgtype, values, dims, data_offset), msgtype,
                                     little_endian=little_endian))
        assert raw[1] == int(little_endian)   # the encapsulation header says the byte order
        slow = TS.deserialize_cdr(raw, msgtype)
        fast = fast_decoder(TS, msgtype)(raw)
        assert_same(fast, slow)
        assert fast.layout.data_offset == data_offset
        # memoryview input (salvaged messages) decodes the same
        assert_same(fast_decoder(TS, msgtype)(memoryview(raw)), slow)


def test_little_endian_data_is_a_view_of_the_bytes():
    raw = bytes(TS.serialize_cdr(multi_array(F32, np.arange(4800, dtype=np.float32), []), F32))
    fast = fast_decoder(TS, F32)(raw)
    assert not fast.data.flags.writeable          # as rosbags' frombuffer array
    if np.little_endian:
        assert fast.data.base is raw                  # no copy of the 19 kB block


@pytest.mark.parametrize('msgtype', sorted(MULTI_ARRAY_TYPES))
def test_truncated_or_corrupt_bytes_never_decode_differently(msgtype):
    """Every prefix, every byte set to 0xff and every extension of a message: the direct decoder
    either gives rosbags' message or refuses (ValueError); where rosbags raises, it refuses."""
    dtype = np.dtype(MULTI_ARRAY_TYPES[msgtype])
    raw = bytes(TS.serialize_cdr(multi_array(msgtype, np.arange(3, dtype=dtype), [('ab', 3, 3), ('xyz', 1, 1)], 1),
                                 msgtype))
    decode = fast_decoder(TS, msgtype)
    variants = [raw[:k] for k in range(len(raw))]
    variants += [raw[:k] + b'\xff' + raw[k + 1:] for k in range(len(raw))]
    variants += [raw + b'\0' * k for k in range(1, 10)]
    refused = 0
    for v in variants:
        try:
            slow = TS.deserialize_cdr(v, msgtype)
        except (SerdeError, ValueError, struct.error, IndexError):
            slow = None
        try:
            fast = decode(v)
        except ValueError:
            refused += 1
            continue
        assert slow is not None, v
        assert_same(fast, slow)
    assert refused > len(raw)   # every prefix at least


def test_decode_multi_array_errors():
    raw = bytes(TS.serialize_cdr(multi_array(F32, np.ones(2, np.float32), [('x', 2, 2)]), F32))
    dims, offset, data = decode_multi_array(raw, np.dtype(np.float32))
    assert dims == [('x', 2, 2)] and offset == 0 and data.tolist() == [1.0, 1.0]
    with pytest.raises(ValueError, match='encapsulation'):
        decode_multi_array(b'\x00\x02\x00\x00' + raw[4:], np.dtype(np.float32))   # PL_CDR: not plain CDR
    with pytest.raises(ValueError, match='label'):
        decode_multi_array(raw[:13] + b'x' + raw[14:], np.dtype(np.float32))   # label without its NUL
    with pytest.raises(ValueError, match='size'):
        decode_multi_array(raw + b'\0' * 4, np.dtype(np.float32))                 # bytes after the data
    with pytest.raises(ValueError, match='data elements'):
        decode_multi_array(raw, np.dtype(np.float32), max_sequence_length=1)


def test_no_direct_decoder_for_other_types_or_other_definitions():
    assert fast_decoder(TS, 'std_msgs/msg/Float64') is None
    other = get_typestore(Stores.EMPTY)
    other.register({'std_msgs/msg/MultiArrayDimension': TS.fielddefs['std_msgs/msg/MultiArrayDimension'],
                    'std_msgs/msg/MultiArrayLayout': TS.fielddefs['std_msgs/msg/MultiArrayLayout'],
                    F32: ([], [('layout', TS.fielddefs[F32][1][0][1]),
                               ('data', TS.fielddefs[F64][1][1][1])])})   # float64 elements under the name
    assert fast_decoder(other, F32) is None
    assert fast_decoder(get_typestore(Stores.EMPTY), F32) is None


def test_reader_gives_the_same_messages_and_reports_malformed_ones(tmp_path):
    """Through BagReader: the audio as rosbags decodes it; a malformed message is kept raw and
    reported as before the direct decoder (rosbags decides)."""
    bag = tmp_path / 'bag'
    rng = np.random.default_rng(1)
    blocks = [rng.standard_normal(n).astype(np.float32) for n in (4800, 0, 17)]
    with BagWriter(bag, storage='mcap') as w:
        w.add_topic('/mic/audio', F32)
        w.add_topic('/squeal/detections', F64)
        for k, x in enumerate(blocks):
            w.write_message('/mic/audio', (k + 1) * 100_000_000, multi_array(F32, x, [('samples', x.size, x.size)]))
        w.write_message('/squeal/detections', 5 * 100_000_000,
                        multi_array(F64, np.arange(6.0), [('rows', 2, 6), ('f,l,b', 3, 3)]))
        good = bytes(TS.serialize_cdr(multi_array(F32, np.ones(3, np.float32), []), F32))
        w.write('/mic/audio', 6 * 100_000_000, good[:-5])   # truncated inside the data
    with BagReader(bag) as r:
        msgs = list(r.messages())
        problems = list(r.problems)
    assert len(msgs) == 5
    for m in msgs[:4]:
        assert_same(m.message, TS.deserialize_cdr(m.rawdata, m.msgtype))
    assert msgs[4].message is None and msgs[4].rawdata == good[:-5]
    assert problems == [f'{bag}: 1 messages on /mic/audio do not deserialise; kept as raw CDR']
