"""Direct CDR decoding of the multi-array messages: the array is a view of the serialised bytes.

``rosbags``' generic deserialiser costs about 11 us per message for a
std_msgs/Float32MultiArray and copies the bytes after the encapsulation
header; a 10-minute bag of 100 ms audio blocks has 6000 of them. The layout
of the multi-array types is fixed (std_msgs, unchanged since ROS 2 Dashing):

- ``layout.dim``: uint32 count, then per dimension a string ``label``
  (uint32 length including its NUL, the bytes, the NUL), padding to 4,
  uint32 ``size``, uint32 ``stride``;
- ``layout.data_offset``: uint32;
- ``data``: uint32 count, padding to the element size (8 bytes only for
  float64, and only when the array is not empty, as rosbags writes and reads
  it), the elements.

Alignment counts from the end of the 4-byte encapsulation header, whose
second byte gives the byte order (1 little-endian, 0 big-endian; OMG CDR,
the DDS-XTypes encapsulation identifiers CDR_BE/CDR_LE).

:func:`decode` builds the message of the typestore's own classes from these
bytes when the typestore defines the type exactly so; anything it does not
accept (truncation, a bad string, trailing bytes, another definition of the
type) it leaves to ``typestore.deserialize_cdr``, so a malformed message
fails there, with rosbags' error. No ROS imports here.
"""
from __future__ import annotations

import struct
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

#: The multi-array types decoded here, by their element type.
MULTI_ARRAY_TYPES = {'std_msgs/msg/Float32MultiArray': 'float32', 'std_msgs/msg/Float64MultiArray': 'float64'}
_LAYOUT = 'std_msgs/msg/MultiArrayLayout'
_DIMENSION = 'std_msgs/msg/MultiArrayDimension'
_U32 = {True: struct.Struct('<I').unpack_from, False: struct.Struct('>I').unpack_from}
_U32X2 = {True: struct.Struct('<II').unpack_from, False: struct.Struct('>II').unpack_from}
#: Layout dimensions decoded here at most (a message with more goes to rosbags).
MAX_DIMS = 64

Decoder = Callable[[bytes | memoryview], Any]


def _base(kind: str) -> tuple[Any, tuple[str, int]]:
    return (Nodetype.BASE, (kind, 0))


def _expected_fielddefs(element: str) -> dict[str, Any]:
    """The field definitions the decoder assumes (rosbags' form of the std_msgs definitions)."""
    return {
        _DIMENSION: [('label', _base('string')), ('size', _base('uint32')), ('stride', _base('uint32'))],
        _LAYOUT: [('dim', (Nodetype.SEQUENCE, ((Nodetype.NAME, _DIMENSION), 0))), ('data_offset', _base('uint32'))],
        'data': [('layout', (Nodetype.NAME, _LAYOUT)), ('data', (Nodetype.SEQUENCE, (_base(element), 0)))],
    }


def fast_decoder(typestore: Typestore, msgtype: str) -> Decoder | None:
    """The direct decoder of ``msgtype`` in ``typestore``, or None when there is none.

    There is one for the types of :data:`MULTI_ARRAY_TYPES` when the typestore
    defines them (and their layout types) as std_msgs does. The decoder returns
    the message, or raises ValueError for bytes it does not take (the caller
    then asks rosbags).
    """
    element = MULTI_ARRAY_TYPES.get(msgtype)
    if element is None:
        return None
    want = _expected_fielddefs(element)
    have = {_DIMENSION: typestore.fielddefs.get(_DIMENSION), _LAYOUT: typestore.fielddefs.get(_LAYOUT),
            'data': typestore.fielddefs.get(msgtype)}
    for name, fields in want.items():
        got = have[name]
        if got is None or list(got[0]) or [(f, tuple(d)) for f, d in got[1]] != fields:
            return None
    cls, layout_cls, dim_cls = (typestore.types[msgtype], typestore.types[_LAYOUT], typestore.types[_DIMENSION])
    dtype = np.dtype(element)
    max_len = typestore.max_sequence_length

    def decode(rawdata: bytes | memoryview) -> Any:
        dims, data_offset, data = decode_multi_array(rawdata, dtype, max_len)
        return cls(layout=layout_cls(dim=[dim_cls(label=label, size=size, stride=stride)
                                          for label, size, stride in dims], data_offset=data_offset),
                   data=data)

    return decode


def decode_multi_array(rawdata: bytes | memoryview, dtype: np.dtype,
                       max_sequence_length: int = 2**32 - 1) -> tuple[list[tuple[str, int, int]], int, np.ndarray]:
    """(layout dimensions as (label, size, stride), data_offset, data) of a serialised multi-array.

    ``data`` is a read-only view of ``rawdata`` (elements of ``dtype``) for
    little-endian bytes on a little-endian host, a byte-swapped copy otherwise,
    as rosbags gives it.

    Raises:
        ValueError: the bytes are not such a message (truncated, bad header,
            string or counts, or more than 3 bytes after the data).
    """
    n = len(rawdata)
    if n < 8 or rawdata[0] != 0 or rawdata[1] not in (0, 1):
        raise ValueError('not a CDR message with a plain encapsulation header')
    little = rawdata[1] == 1
    u32, u32x2 = _U32[little], _U32X2[little]
    # Positions below are in the body (after the 4-byte header), as CDR aligns them.
    body = n - 4
    ndim = u32(rawdata, 4)[0]
    pos = 4
    if ndim > MAX_DIMS or ndim > max_sequence_length or pos + ndim > body:
        raise ValueError(f'{ndim} layout dimensions')
    dims = []
    for _ in range(ndim):
        pos = (pos + 3) & -4
        if pos + 4 > body:
            raise ValueError('truncated in the layout')
        length = u32(rawdata, 4 + pos)[0]
        end = pos + 4 + length
        if length < 1 or end > body or rawdata[4 + end - 1] != 0:
            raise ValueError(f'bad label string at body byte {pos}')
        label = bytes(rawdata[4 + pos + 4:4 + end - 1]).decode()
        pos = (end + 3) & -4
        if pos + 8 > body:
            raise ValueError('truncated in the layout')
        size, stride = u32x2(rawdata, 4 + pos)
        dims.append((label, size, stride))
        pos += 8
    pos = (pos + 3) & -4
    if pos + 8 > body:
        raise ValueError('truncated before the data')
    data_offset, count = u32x2(rawdata, 4 + pos)
    pos += 8
    itemsize = dtype.itemsize
    if count > max_sequence_length:
        raise ValueError(f'{count} data elements')
    if count and itemsize > 4:
        pos = (pos + itemsize - 1) & -itemsize
    stop = pos + count * itemsize
    if stop > body or stop + 4 + 3 < n:
        raise ValueError('data size does not match the message size')
    # Native elements, swapped when the byte orders differ (rosbags' arrays are native too).
    data = np.frombuffer(rawdata, dtype=dtype.newbyteorder('='), count=count, offset=4 + pos)
    if little != (sys.byteorder == 'little'):
        data = data.byteswap()
    return dims, data_offset, data
