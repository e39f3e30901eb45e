"""MCAP checksums written by BagWriter, damage found by BagReader, metadata that survives conversion.

The CRCs are checked against an independent parse of the file with the record layout of
https://mcap.dev/spec (chunk ``uncompressed_crc``, Data End ``data_section_crc``, Footer
``summary_crc``) and zlib's CRC-32, and by rosbags' own reader, which verifies a chunk's CRC when
it is non-zero.
"""
from __future__ import annotations

import json
import shutil
import struct
import zlib
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from squeal_ros.bags import BagReader, BagWriter
from squeal_ros.bags import messages as M
from squeal_ros.bags.reader import META_TOPIC

T0 = 1_765_000_000_000_000_000
BLOCK = 2400


def records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start byte, content length) of every top-level record, magic to footer."""
    out, pos = [], 8
    while pos < len(data) - 8:
        op = data[pos]
        (n,) = struct.unpack_from('<Q', data, pos + 1)
        out.append((op, pos, n))
        pos += 9 + n
    return out


def chunk_contents(data: bytes, pos: int) -> tuple[int, bytes]:
    """Stored uncompressed_crc and the (uncompressed, no compression here) records of a chunk."""
    body = pos + 9
    _start, _end, usize, crc = struct.unpack_from('<QQQI', data, body)
    (clen,) = struct.unpack_from('<I', data, body + 28)
    assert clen == 0  # compression '' (the writer's default)
    (csize,) = struct.unpack_from('<Q', data, body + 32)
    payload = data[body + 40:body + 40 + csize]
    assert csize == usize
    return crc, payload


def write_blocks(path: Path, n: int = 30, every: int = 10, custom: dict | None = None) -> list[np.ndarray]:
    """n audio blocks of distinct values, a chunk closed every ``every`` blocks."""
    blocks = [np.full(BLOCK, k, np.float32) + np.arange(BLOCK, dtype=np.float32) * 1e-3 for k in range(n)]
    with BagWriter(path, custom_data=custom, meta_topic=custom is not None) as w:
        for k, b in enumerate(blocks):
            w.write_message('/mic/audio', T0 + k * 100_000_000, M.float32_multi_array(b))
            if k % every == every - 1:
                w.checkpoint()
    return blocks


def test_written_crcs_match_an_independent_computation(tmp_path):
    write_blocks(tmp_path / 'bag')
    data = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    recs = records(data)
    chunks = [pos for op, pos, _ in recs if op == 0x06]
    assert len(chunks) == 3
    for pos in chunks:
        crc, payload = chunk_contents(data, pos)
        assert crc != 0 and crc == zlib.crc32(payload)
    (data_end,) = [pos for op, pos, _ in recs if op == 0x0F]
    assert struct.unpack_from('<I', data, data_end + 9)[0] == zlib.crc32(data[:data_end])
    footer = len(data) - 8 - 29
    assert data[footer] == 0x02
    summary_start, _offsets, summary_crc = struct.unpack_from('<QQI', data, footer + 9)
    assert summary_start == data_end + 13
    assert summary_crc == zlib.crc32(data[summary_start:footer + 25])
    # rosbags verifies a non-zero chunk CRC when it decodes the chunk.
    with Reader(tmp_path / 'bag') as r:
        assert sum(1 for _ in r.messages()) == 30


def test_flipped_bytes_in_a_chunk_are_reported_and_skipped(tmp_path):
    blocks = write_blocks(tmp_path / 'bag')
    path = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(path.read_bytes())
    second = [pos for op, pos, _ in records(bytes(data)) if op == 0x06][1]
    # Inside the samples of a message of the second chunk (blocks 10-19).
    data[second + 4000:second + 4200] = bytes(b ^ 0x5A for b in data[second + 4000:second + 4200])
    path.write_bytes(bytes(data))
    with BagReader(tmp_path / 'bag') as bag:
        got = list(bag.messages(['/mic/audio']))
        problems = list(bag.problems)
    assert any(f'chunk at byte {second}' in p and 'CRC' in p for p in problems), problems
    assert any('read 20 of the 30 messages' in p for p in problems), problems
    # The other chunks come back exactly; nothing of the damaged one is returned.
    values = [np.asarray(cast(Any, m.message).data) for m in got]
    assert len(values) == 20
    for v, k in zip(values, [*range(10), *range(20, 30)]):
        np.testing.assert_array_equal(v, blocks[k])


def test_damage_outside_chunks_is_reported(tmp_path):
    write_blocks(tmp_path / 'bag')
    path = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(path.read_bytes())
    index = [pos for op, pos, _ in records(bytes(data)) if op == 0x07][0]
    data[index + 20] ^= 0xFF  # a timestamp in a message index, which no chunk CRC covers
    path.write_bytes(bytes(data))
    with BagReader(tmp_path / 'bag') as bag:
        n = sum(1 for _ in bag.messages())
        assert any('data section' in p and 'CRC' in p for p in bag.problems), bag.problems
    assert n == 30  # every chunk intact: every message read record by record


def test_strict_reader_refuses_a_damaged_chunk(tmp_path):
    from squeal_ros.bags import BagError

    write_blocks(tmp_path / 'bag')
    path = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(path.read_bytes())
    first = [pos for op, pos, _ in records(bytes(data)) if op == 0x06][0]
    data[first + 3000] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match='CRC'):
        BagReader(tmp_path / 'bag', strict=True).open()


def test_meta_topic_survives_rosbags_convert(tmp_path):
    from rosbags.convert import convert

    custom = {'squeal_ros.mounting': 'onboard', 'squeal_ros.ground_truth': json.dumps({'events': [1, 2]})}
    write_blocks(tmp_path / 'bag', n=5, every=5, custom=custom)
    with BagReader(tmp_path / 'bag') as bag:
        assert bag.custom_data == custom
        (meta,) = list(bag.messages([META_TOPIC]))
        assert meta.timestamp_ns == T0 and json.loads(cast(Any, meta.message).data) == custom
    convert([tmp_path / 'bag'], tmp_path / 'converted', dst_storage='sqlite3', dst_version=9, compress=None,
            compress_mode='file', default_typestore=None, typestore=None, exclude_topics=(),
            include_topics=(), exclude_msgtypes=(), include_msgtypes=())
    with BagReader(tmp_path / 'converted') as bag:
        # rosbags-convert drops custom_data: what is there comes from the meta topic.
        assert not bag.metadata.get('custom_data')
        assert bag.custom_data == custom
        assert bag.problems == []
    shutil.rmtree(tmp_path / 'converted')


BAGS = Path(__file__).resolve().parents[2] / 'bags'


def _convert(src: Path, dst: Path, storage: str) -> None:
    from rosbags.convert import convert

    convert([src], dst, dst_storage=storage, dst_version=9, compress=None, compress_mode='file',
            default_typestore=None, typestore=None, exclude_topics=(), include_topics=(), exclude_msgtypes=(),
            include_msgtypes=())


def test_converted_sample_bag_keeps_truth_and_mounting(tmp_path):
    from squeal_ros.cli.report import compare_with_truth
    from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag

    truth = json.loads((BAGS / 'wayside_curve' / 'ground_truth.json').read_text())
    _convert(BAGS / 'wayside_curve', tmp_path / 'wayside', 'mcap')
    assert not (tmp_path / 'wayside' / 'ground_truth.json').exists()
    result = analyze_bag(tmp_path / 'wayside', AnalysisConfig())
    assert result.truth == truth and result.sample_rate_hz == 24000.0
    rows = compare_with_truth(result)
    assert [r['kind'] for r in rows].count('squeal_train') == 3
    assert all(r['found'] and r['matched'] for r in rows if r['kind'] == 'squeal_train')
    # The onboard bag's mounting (which sets the detector's Doppler tolerance) survives too.
    _convert(BAGS / 'onboard_run', tmp_path / 'onboard', 'sqlite3')
    with BagReader(tmp_path / 'onboard') as bag:
        assert not bag.metadata.get('custom_data')
        assert bag.custom_data['squeal_ros.mounting'] == 'onboard'
        assert bag.custom_data['squeal_ros.sample_rate_hz'] == '24000'


def test_damaged_sample_bag_is_not_analysed_silently(tmp_path):
    from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag

    shutil.copytree(BAGS / 'onboard_run', tmp_path / 'bag')
    path = tmp_path / 'bag' / 'onboard_run.mcap'
    data = bytearray(path.read_bytes())
    chunks = [pos for op, pos, _ in records(bytes(data)) if op == 0x06]
    hit = chunks[len(chunks) // 2]
    # 200 bytes of audio samples flipped, as in a bad copy.
    data[hit + 50_000:hit + 50_200] = bytes(b ^ 0xFF for b in data[hit + 50_000:hit + 50_200])
    path.write_bytes(bytes(data))
    result = analyze_bag(tmp_path / 'bag', AnalysisConfig())
    assert any(f'chunk at byte {hit}' in p and 'CRC' in p for p in result.problems), result.problems
    assert any('messages listed in metadata.yaml' in p for p in result.problems), result.problems
