"""Table and audio message layouts."""
import array
import math

import numpy as np
import pytest
from std_msgs.msg import Float32MultiArray, MultiArrayDimension

from squeal_ros.nodes.messages import decode_audio, decode_table, encode_table
from squeal_ros.validation import ParameterError
from squeal_ros.wire import PREDICTED_COLUMNS


def test_table_layout_and_round_trip():
    m = len(PREDICTED_COLUMNS)
    rows = np.full((2, m), math.nan)
    rows[:, :7] = [[1170.4, 85.0, 84.9, 101.2, 0.02, 1.3, math.nan],
                   [2340.8, 70.0, 71.2, 86.0, 0.001, math.nan, 1170.4]]
    rows[0, 7:] = np.arange(1, m - 6)
    msg = encode_table(rows, PREDICTED_COLUMNS)
    d0, d1 = msg.layout.dim
    assert (d0.label, d0.size, d0.stride) == ('tone', 2, 2 * m)
    assert (d1.label, d1.size, d1.stride) == (','.join(PREDICTED_COLUMNS), m, m)
    assert msg.layout.data_offset == 0 and len(msg.data) == 2 * m
    cols, back = decode_table(msg)
    assert cols == PREDICTED_COLUMNS
    np.testing.assert_array_equal(back, rows)   # NaN positions included


def test_zero_rows_keep_the_labels():
    msg = encode_table(np.zeros((0, 5)), ('a', 'b', 'c', 'd', 'e'))
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('tone', 0, 0), ('a,b,c,d,e', 5, 5)]
    cols, rows = decode_table(msg)
    assert rows.shape == (0, 5) and cols == ('a', 'b', 'c', 'd', 'e')


def test_table_errors():
    with pytest.raises(ParameterError):
        encode_table(np.zeros((2, 3)), ('a', 'b'))
    msg = encode_table(np.ones((2, 2)), ('a', 'b'))
    msg.layout.dim[0].size = 3
    with pytest.raises(ParameterError):
        decode_table(msg)


def audio(samples, dims=(), offset=0):
    m = Float32MultiArray()
    m.data = array.array('f', np.asarray(samples, np.float32).tobytes())
    m.layout.dim = [MultiArrayDimension(label=f'd{i}', size=s, stride=s) for i, s in enumerate(dims)]
    m.layout.data_offset = offset
    return m


def test_audio_layouts():
    x = np.arange(6, dtype=np.float32)
    np.testing.assert_array_equal(decode_audio(audio(x)), x)
    np.testing.assert_array_equal(decode_audio(audio(x, (6,))), x)
    np.testing.assert_array_equal(decode_audio(audio(x, (1, 6))), x)
    np.testing.assert_array_equal(decode_audio(audio(x, (6, 1))), x)
    np.testing.assert_array_equal(decode_audio(audio(x, (4,), offset=2)), x[2:])
    assert decode_audio(audio([])).size == 0
    for bad in [dict(dims=(2, 3)), dict(dims=(5,)), dict(dims=(1, 1, 6)), dict(offset=7)]:
        with pytest.raises(ParameterError):
            decode_audio(audio(x, **bad))
