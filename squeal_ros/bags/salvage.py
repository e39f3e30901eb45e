"""Read what can be read from a damaged rosbag2 storage file.

The ``rosbags`` readers need an intact file: an MCAP file must end with its
footer and an sqlite3 database must answer the queries that count the
messages. A recorder that was killed, a full disk or a copy that stopped
half-way leave files that fail those checks although most of their messages
are intact. The functions here scan such files record by record (MCAP) or row
block by row block (sqlite3), keep every complete message and describe what
was lost. No ROS imports here.

MCAP record layout: https://mcap.dev/spec (opcodes 0x03 schema, 0x04 channel,
0x05 message, 0x06 chunk, 0x0F data end). rosbag2 sqlite3 schema: tables
``topics``, ``messages`` and, from schema version 4 (Iron, Jazzy),
``message_definitions``.
"""
from __future__ import annotations

import mmap
import sqlite3
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from zlib import crc32

from lz4.frame import LZ4FrameDecompressor  # type: ignore[import-untyped]
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
)
from rosbags.rosbag2.metadata import parse_qos

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

MCAP_MAGIC = b'\x89MCAP0\r\n'
_DEF_FORMATS = {
    'ros2msg': MessageDefinitionFormat.MSG,
    'ros2idl': MessageDefinitionFormat.IDL,
    'omgidl': MessageDefinitionFormat.IDL,
}
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_MSG_HEAD = struct.Struct('<HIQQ')
_CHUNK_HEAD = struct.Struct('<QQQI')
#: Rows read per sqlite3 query when scanning a damaged ``messages`` table.
SQLITE_BLOCK = 256


@dataclass
class Salvage:
    """Connections and complete messages recovered from one storage file.

    Attributes:
        path: the storage file.
        connections: one rosbags ``Connection`` per channel or topic row found.
        messages: (timestamp ns, connection id, CDR bytes), in time order.
        problems: what was damaged and what was lost, each naming the file.
    """

    path: Path
    connections: list[Connection] = field(default_factory=list)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def _definition(encoding: str, text: str) -> MessageDefinition:
    fmt = _DEF_FORMATS.get(encoding, MessageDefinitionFormat.NONE)
    return MessageDefinition(fmt, text if fmt != MessageDefinitionFormat.NONE else '')


def _connection(cid: int, topic: str, msgtype: str, msgdef: MessageDefinition,
                digest: str, qos_yaml: str, encoding: str = 'cdr') -> Connection:
    try:
        qos = parse_qos(qos_yaml)
    except Exception:  # noqa: BLE001 - a damaged QoS string only loses the QoS
        qos = []
    return Connection(cid, topic, msgtype, msgdef, digest, 0, ConnectionExtRosbag2(encoding, qos), None)


class _Truncated(Exception):
    """A record extends past the end of the available bytes."""


def _string(buf: memoryview, pos: int, end: int) -> tuple[str, int]:
    if pos + 4 > end:
        raise _Truncated
    (n,) = _U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise _Truncated
    return bytes(buf[pos + 4:pos + 4 + n]).decode(errors='replace'), pos + 4 + n


def _channel_metadata(buf: memoryview, pos: int, end: int) -> dict[str, str]:
    (n,) = _U32.unpack_from(buf, pos)
    pos, stop = pos + 4, min(pos + 4 + n, end)
    meta: dict[str, str] = {}
    while pos < stop:
        key, pos = _string(buf, pos, stop)
        meta[key], pos = _string(buf, pos, stop)
    return meta


class _McapScan:
    """State of one linear scan through the records of an MCAP file."""

    def __init__(self, path: Path, size: int) -> None:
        self.path = path
        self.size = size
        self.schemas: dict[int, tuple[str, MessageDefinition]] = {
            0: ('', MessageDefinition(MessageDefinitionFormat.NONE, ''))}
        self.connections: dict[int, Connection] = {}
        self.messages: list[tuple[int, int, bytes]] = []
        self.problems: list[str] = []

    def record(self, op: int, buf: memoryview, pos: int, end: int, nested: bool) -> None:
        """Interpret one complete record whose content is ``buf[pos:end]``."""
        if op == 0x03:
            (sid,) = _U16.unpack_from(buf, pos)
            name, p = _string(buf, pos + 2, end)
            encoding, p = _string(buf, p, end)
            (n,) = _U32.unpack_from(buf, p)
            text = bytes(buf[p + 4:p + 4 + n]).decode(errors='replace')
            self.schemas[sid] = (name, _definition(encoding, text))
        elif op == 0x04:
            cid, sid = struct.unpack_from('<HH', buf, pos)
            topic, p = _string(buf, pos + 4, end)
            encoding, p = _string(buf, p, end)
            meta = _channel_metadata(buf, p, end)
            name, msgdef = self.schemas.get(sid, ('', MessageDefinition(MessageDefinitionFormat.NONE, '')))
            self.connections[cid] = _connection(cid, topic, name, msgdef, meta.get('topic_type_hash', ''),
                                                meta.get('offered_qos_profiles', ''), encoding)
        elif op == 0x05:
            cid, _seq, log_time, _pub = _MSG_HEAD.unpack_from(buf, pos)
            self.messages.append((log_time, cid, bytes(buf[pos + _MSG_HEAD.size:end])))
        elif op == 0x06 and not nested:
            self.chunk(buf, pos, end, complete=True)

    def chunk(self, buf: memoryview, pos: int, end: int, complete: bool) -> None:
        """Records of a chunk; ``complete`` False when the file ends inside it."""
        where = f'{self.path}: chunk at byte {pos - 9}'
        if pos + _CHUNK_HEAD.size > end:
            return
        _start, _stop, usize, crc = _CHUNK_HEAD.unpack_from(buf, pos)
        compression, p = _string(buf, pos + _CHUNK_HEAD.size, end)
        if p + 8 > end:
            return
        (csize,) = _U64.unpack_from(buf, p)
        payload = bytes(buf[p + 8:min(p + 8 + csize, end)])
        try:
            if compression == '':
                inner = payload
            elif compression == 'zstd':
                inner = zstd.ZstdDecompressor().decompress(payload) if not complete else zstd.decompress(payload)
            elif compression == 'lz4':
                inner = LZ4FrameDecompressor().decompress(payload)
            else:
                self.problems.append(f'{where} uses unsupported compression {compression!r}; its messages are lost')
                return
        except Exception as err:  # noqa: BLE001 - any decoder failure loses this chunk only
            self.problems.append(f'{where} cannot be decompressed ({err}); its messages are lost')
            return
        if complete and crc and crc32(inner) != crc:
            self.problems.append(f'{where} fails its CRC check; its messages are lost')
            return
        self.records(memoryview(inner), 0, len(inner), nested=True)

    def records(self, buf: memoryview, pos: int, end: int, nested: bool) -> None:
        """Every complete record of ``buf[pos:end]``; stops at a truncated one."""
        while pos + 9 <= end:
            op = buf[pos]
            (length,) = _U64.unpack_from(buf, pos + 1)
            body, stop = pos + 9, pos + 9 + length
            if op == 0x0F and not nested:
                return
            if stop > end:
                if nested:
                    return
                self.problems.append(
                    f'{self.path}: truncated at byte {end} (a record of type 0x{op:02x} at byte {pos} '
                    f'needs {stop - end} more bytes); the messages before that point were read')
                if op == 0x06:
                    self.chunk(buf, body, end, complete=False)
                return
            try:
                self.record(op, buf, body, stop, nested)
            except (struct.error, _Truncated, UnicodeDecodeError):
                self.problems.append(f'{self.path}: malformed record of type 0x{op:02x} at byte {pos} skipped')
            pos = stop
        if not nested and pos < end:
            self.problems.append(f'{self.path}: truncated at byte {end} inside a record header')


_FOOTER_SIZE = 9 + 8 + 8 + 4
_DATA_END_SIZE = 9 + 4


def _file_crc(fh, start: int, stop: int) -> int:
    fh.seek(start)
    crc, left = 0, stop - start
    while left > 0:
        block = fh.read(min(1 << 20, left))
        if not block:
            break
        crc = crc32(block, crc)
        left -= len(block)
    return crc


def check_mcap_crcs(path: Path) -> list[str]:
    """Problems found by the whole-file CRCs of a finished MCAP file.

    Checks the Data End ``data_section_crc`` (bytes from the start of the
    file to the Data End record) and the Footer ``summary_crc`` (summary
    start through the Footer's ``summary_offset_start``), each only when it
    is stored (non-zero; https://mcap.dev/spec). A file without a footer is
    not judged here (the rosbags reader and :func:`salvage_mcap` report
    truncation).

    Raises:
        OSError: the file cannot be read.
    """
    size = path.stat().st_size
    footer_at = size - len(MCAP_MAGIC) - _FOOTER_SIZE
    if footer_at < len(MCAP_MAGIC):
        return []
    problems = []
    with path.open('rb') as fh:
        fh.seek(footer_at)
        footer = fh.read(_FOOTER_SIZE)
        if footer[0] != 0x02 or fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            return []
        summary_start = _U64.unpack_from(footer, 9)[0]
        (summary_crc,) = _U32.unpack_from(footer, _FOOTER_SIZE - 4)
        if summary_start >= footer_at:
            return [f'{path}: the footer points its summary past the end (byte {summary_start})']
        data_end_at = (summary_start or footer_at) - _DATA_END_SIZE
        if data_end_at >= len(MCAP_MAGIC):
            fh.seek(data_end_at)
            head = fh.read(_DATA_END_SIZE)
            if head[0] == 0x0F:
                (data_crc,) = _U32.unpack_from(head, 9)
                if data_crc and _file_crc(fh, 0, data_end_at) != data_crc:
                    problems.append(f'{path}: the data section (bytes 0-{data_end_at}) fails its CRC check')
        if summary_start and summary_crc and _file_crc(fh, summary_start, footer_at + _FOOTER_SIZE - 4) != summary_crc:
            problems.append(f'{path}: the summary section (from byte {summary_start}) fails its CRC check')
    return problems


def salvage_mcap(path: Path) -> Salvage:
    """Every complete message of a possibly truncated or damaged MCAP file.

    Raises:
        OSError: the file cannot be opened.
        ValueError: the file does not start with the MCAP magic.
    """
    out = Salvage(path)
    with path.open('rb') as fh:
        size = path.stat().st_size
        if size < len(MCAP_MAGIC) or fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise ValueError(f'{path} is not an MCAP file (bad magic)')
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            scan = _McapScan(path, size)
            view = memoryview(mm)
            try:
                scan.records(view, len(MCAP_MAGIC), size, nested=False)
            finally:
                view.release()
    known = {cid for _, cid, _ in scan.messages}
    orphans = sum(1 for _, cid, _ in scan.messages if cid not in scan.connections)
    if orphans:
        scan.problems.append(f'{path}: {orphans} messages of channels without a channel record dropped')
    counts = {cid: 0 for cid in known}
    for _, cid, _ in scan.messages:
        counts[cid] += 1
    out.connections = [c._replace(msgcount=counts.get(c.id, 0)) for c in scan.connections.values()]
    out.messages = sorted((m for m in scan.messages if m[1] in scan.connections), key=lambda m: m[0])
    out.problems = scan.problems
    return out


def _rows(cur: sqlite3.Cursor, lo: int, hi: int) -> list[tuple[int, int, int, bytes]]:
    return cur.execute('SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? AND id < ?',
                       (lo, hi)).fetchall()


def _scan_block(cur: sqlite3.Cursor, lo: int, hi: int, out: list, lost: list[int]) -> None:
    """Rows with ids in [lo, hi); bisect a failing block down to single rows."""
    try:
        out.extend(_rows(cur, lo, hi))
    except sqlite3.DatabaseError:
        if hi - lo == 1:
            lost.append(lo)
            return
        mid = (lo + hi) // 2
        _scan_block(cur, lo, mid, out, lost)
        _scan_block(cur, mid, hi, out, lost)


def salvage_sqlite3(path: Path) -> Salvage:
    """Every readable message of a possibly damaged rosbag2 sqlite3 database.

    Raises:
        ValueError: the ``topics`` table cannot be read, so no message can be
            attributed to a topic.
    """
    out = Salvage(path)
    con = sqlite3.connect(f'file:{path}?mode=ro&immutable=1', uri=True)
    try:
        cur = con.cursor()
        try:
            cols = [row[1] for row in cur.execute('PRAGMA table_info(topics)')]
            rows = cur.execute(f'SELECT {", ".join(cols)} FROM topics').fetchall()
        except sqlite3.DatabaseError as err:
            raise ValueError(f'{path}: the topics table cannot be read ({err})') from None
        if not cols:
            raise ValueError(f'{path}: no topics table (not a rosbag2 sqlite3 database)')
        defs: dict[str, MessageDefinition] = {}
        try:
            for name, enc, text in cur.execute(
                    'SELECT topic_type, encoding, encoded_message_definition FROM message_definitions'):
                defs[name] = _definition(enc, text)
        except sqlite3.DatabaseError:
            pass  # older schema or damaged table: definitions only help decoding
        conns = {}
        for row in rows:
            rec = dict(zip(cols, row))
            conns[rec['id']] = _connection(
                rec['id'], rec['name'], rec['type'],
                defs.get(rec['type'], MessageDefinition(MessageDefinitionFormat.NONE, '')),
                rec.get('type_description_hash', '') or '', rec.get('offered_qos_profiles', '') or '',
                rec.get('serialization_format', 'cdr'))
        try:
            (top,) = cur.execute('SELECT max(id) FROM messages').fetchone()
        except sqlite3.DatabaseError:
            top = None
        found: list[tuple[int, int, int, bytes]] = []
        lost: list[int] = []
        lo, empty_after_last = 1, 0
        # Without max(id) (damaged right edge of the b-tree) scan on until a
        # long run of empty blocks past the last row found.
        while (top is not None and lo <= top) or (top is None and empty_after_last < 64):
            before = len(found)
            _scan_block(cur, lo, lo + SQLITE_BLOCK, found, lost)
            empty_after_last = 0 if len(found) > before else empty_after_last + 1
            lo += SQLITE_BLOCK
    finally:
        con.close()
    if lost:
        out.problems.append(f'{path}: {len(lost)} message rows unreadable (database disk image is malformed); '
                            f'{len(found)} rows read')
    counts: dict[int, int] = {}
    msgs = []
    for _rid, tid, stamp, data in sorted(found, key=lambda r: (r[2], r[0])):
        if tid in conns:
            counts[tid] = counts.get(tid, 0) + 1
            msgs.append((stamp, tid, bytes(data)))
    out.connections = [c._replace(msgcount=counts.get(c.id, 0)) for c in conns.values()]
    out.messages = msgs
    return out
