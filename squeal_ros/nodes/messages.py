"""Message layouts of the squeal topics.

Tables (``/squeal/predicted_tones``, ``/squeal/detections``) are
``std_msgs/Float64MultiArray`` with a 2-D row-major layout::

    layout.dim[0]: label "tone", size n (rows), stride n * m
    layout.dim[1]: label "<col1>,<col2>,...", size m (columns), stride m
    layout.data_offset: 0
    data: n * m float64, row after row; NaN where a value does not apply

Zero rows (n = 0) when nothing is predicted or detected; the column
labels are there all the same.

Audio (``/mic/audio``) is ``std_msgs/Float32MultiArray``, one mono block per
message. Accepted layouts: no dims (all of ``data`` after
``layout.data_offset`` is the block), one dim whose size matches the data,
or two dims of which one has size 1 (a 1 x n or n x 1 matrix). Anything
else (several channels, sizes that do not match the data) is refused with a
reason. ``data`` arrives as ``array.array('f')`` and is viewed, not copied,
with ``np.frombuffer``.
"""
from __future__ import annotations

import array
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from std_msgs.msg import Float32MultiArray, Float64MultiArray, MultiArrayDimension

from squeal_ros.validation import ParameterError
from squeal_ros.wire import ROW_LABEL, column_label

__all__ = ['decode_audio', 'decode_table', 'encode_table']



def encode_table(rows: NDArray[np.float64], columns: Sequence[str]) -> Float64MultiArray:
    """A Float64MultiArray holding ``rows`` (n x len(columns); n may be 0)."""
    m = len(columns)
    a = np.ascontiguousarray(rows, dtype=np.float64)
    if a.size == 0:
        a = np.zeros((0, m))
    if a.ndim != 2 or a.shape[1] != m:
        raise ParameterError('rows', a.shape, f'an (n, {m}) array for columns {",".join(columns)}')
    n = a.shape[0]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=ROW_LABEL, size=n, stride=n * m),
                      MultiArrayDimension(label=column_label(tuple(columns)), size=m, stride=m)]
    msg.layout.data_offset = 0
    msg.data = array.array('d', a.tobytes())
    return msg


def decode_table(msg: Float64MultiArray) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """Column names and the (n, m) rows of a table message.

    Raises:
        ParameterError: the layout is not the 2-D table layout above or does not match the data.
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != ROW_LABEL:
        raise ParameterError('layout.dim', [d.label for d in dims], f'two dims, the first labelled "{ROW_LABEL}"')
    columns = tuple(c for c in dims[1].label.split(',') if c)
    n, m = int(dims[0].size), int(dims[1].size)
    if m != len(columns):
        raise ParameterError('layout.dim[1].size', m, f'{len(columns)} (the number of column labels)')
    data = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
    off = int(msg.layout.data_offset)
    if data.size - off != n * m:
        raise ParameterError('data', data.size, f'data_offset + rows x columns = {off + n * m} values')
    return columns, data[off:].reshape(n, m)


def decode_audio(msg: Float32MultiArray) -> NDArray[np.float32]:
    """The mono block of an audio message, as a read-only float32 view.

    Raises:
        ParameterError: a layout that is not mono or does not match the data (the reason names it).
    """
    raw = msg.data
    data = np.frombuffer(raw, dtype=np.float32) if len(raw) else np.zeros(0, dtype=np.float32)
    off = int(msg.layout.data_offset)
    if off > data.size:
        raise ParameterError('layout.data_offset', off, f'at most the data length {data.size}')
    data = data[off:]
    sizes = [int(d.size) for d in msg.layout.dim]
    if not sizes:
        return data
    if len(sizes) > 2:
        raise ParameterError('layout.dim', sizes, 'at most 2 dims (a mono block)')
    if len(sizes) == 2 and min(sizes) != 1:
        raise ParameterError('layout.dim', sizes, 'one mono channel (a 1 x n or n x 1 layout)')
    n = max(sizes)
    if n != data.size:
        raise ParameterError('layout.dim.size', n, f'the number of samples after data_offset ({data.size})')
    return data
