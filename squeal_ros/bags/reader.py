"""Read rosbag2 bags (sqlite3 and MCAP), as written by ROS 2 or by this package.

A bag is a directory with ``metadata.yaml`` and one or more storage files
(``*.mcap`` or ``*.db3``), or a single storage file. :class:`BagReader` lists
its topics, iterates its messages in time order and deserialises the types
the ``rosbags`` typestore knows (the ROS 2 Jazzy store plus every definition
stored in the bag). Messages of other types are kept as raw CDR bytes with
their type name, so they can still be replayed or copied.

Damaged bags (a recorder killed before it closed the file, a truncated copy,
a corrupt database, an MCAP file whose stored CRCs do not match its bytes)
are read as far as they can be: the intact messages are returned and
:attr:`BagReader.problems` says, naming the file, what was lost. An MCAP file
whose data or summary CRC fails is read chunk by chunk, and a chunk whose own
CRC fails is skipped whole: its messages are reported lost, never returned
with wrong bytes.
``strict=True`` raises :class:`BagError` instead. No ROS imports here.

Example::

    with BagReader('bags/wayside_curve') as bag:
        for msg in bag.messages(topics=['/mic/audio']):
            print(msg.timestamp_ns, msg.message)
"""
from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from rosbags.interfaces import Connection, MessageDefinitionFormat, Qos
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from squeal_ros.bags.cdr import Decoder, fast_decoder
from squeal_ros.bags.salvage import MCAP_MAGIC, Salvage, check_mcap_crcs, salvage_mcap, salvage_sqlite3
from squeal_ros.validation import ParameterError

STORAGE_SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}
#: Topic holding a bag's ``custom_data`` pairs as one JSON object
#: (std_msgs/String), so that they survive conversions that drop
#: ``metadata.yaml`` custom_data.
META_TOPIC = '/squeal_ros/meta'
META_TYPE = 'std_msgs/msg/String'


class BagError(Exception):
    """A bag cannot be read, or (strict mode) was only read in part.

    Attributes:
        path: the bag directory or storage file.
        problem: what is wrong, in words.
    """

    def __init__(self, path: Path | str, problem: str) -> None:
        self.path = Path(path)
        # One line: library messages (YAML parser errors) span several.
        problem = ' '.join(problem.split())
        self.problem = problem
        super().__init__(f'{path}: {problem}')


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes:
        name: topic name.
        msgtype: message type, e.g. ``std_msgs/msg/Float32MultiArray``.
        message_count: messages of this topic in the bag.
        offered_qos: QoS profiles offered by the recorded publishers.
        known: whether the reader can deserialise the type.
        msgdef: message definition stored in the bag ('' when none).
        msgdef_format: ``'ros2msg'``, ``'ros2idl'`` or ``''``.
        type_hash: ``RIHS01_...`` type description hash ('' when not stored).
    """

    name: str
    msgtype: str
    message_count: int
    offered_qos: tuple[Qos, ...]
    known: bool
    msgdef: str = ''
    msgdef_format: str = ''
    type_hash: str = ''


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag.

    Attributes:
        topic: topic name.
        msgtype: message type name.
        timestamp_ns: receive (log) time, ns since the Unix epoch.
        rawdata: serialised message, CDR with its 4-byte encapsulation header.
        message: the deserialised rosbags message, or None when the type is
            unknown, decoding was not asked for, or the bytes do not decode.
    """

    topic: str
    msgtype: str
    timestamp_ns: int
    rawdata: bytes
    message: Any = None   # a rosbags message class of the topic's type


def jazzy_typestore() -> Typestore:
    """A fresh typestore of the ROS 2 Jazzy message types (rosbags' snapshot)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _format_name(fmt: MessageDefinitionFormat) -> str:
    return {MessageDefinitionFormat.MSG: 'ros2msg', MessageDefinitionFormat.IDL: 'ros2idl'}.get(fmt, '')


def register_definition(typestore: Typestore, msgtype: str, fmt: str, text: str) -> bool:
    """Add a stored message definition (rosbag2 concatenated format) to ``typestore``.

    Types already in the store are left alone (a bag of another distribution
    must not replace the Jazzy definitions).

    Returns:
        True if ``msgtype`` can be deserialised afterwards.
    """
    if msgtype in typestore.fielddefs:
        return True
    if not text:
        return False
    try:
        if fmt == 'ros2msg':
            types = get_types_from_msg(text, msgtype)
        elif fmt == 'ros2idl':
            sep = '=' * 80 + '\n'
            types = {}
            parts = text.split(sep)[1:] if text.startswith(sep + 'IDL: ') else [text]
            for part in parts:
                types.update(get_types_from_idl(part.split('\n', 1)[1] if part.startswith('IDL: ') else part))
        else:
            return False
        typestore.register({k: v for k, v in types.items() if k not in typestore.fielddefs})
        typestore.get_msgdef(msgtype)
    except Exception:  # noqa: BLE001 - a bad stored definition only leaves the type raw
        return False
    return msgtype in typestore.fielddefs


def _storage_files(path: Path) -> list[Path]:
    files = sorted(p for p in path.iterdir() if p.suffix in STORAGE_SUFFIXES)
    if not files:
        raise BagError(path, 'no metadata.yaml and no .mcap or .db3 storage file in the directory')
    return files


def _check_storage_file(path: Path) -> None:
    """Refuse, before any parsing, a file that cannot be a bag's storage file."""
    if path.suffix not in STORAGE_SUFFIXES:
        raise BagError(path, 'not a bag: give a rosbag2 directory, its metadata.yaml, or a .mcap or .db3 file')
    if path.stat().st_size == 0:
        raise BagError(path, 'empty file')
    if path.suffix == '.mcap':
        with path.open('rb') as fh:
            if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(path, 'not an MCAP file (it does not start with the MCAP magic bytes)')


def _metadata(path: Path) -> dict:
    try:
        data = yaml.safe_load((path / 'metadata.yaml').read_text())
        return data['rosbag2_bagfile_information']
    except Exception:  # noqa: BLE001 - damaged metadata: fall back to the storage files
        return {}


class BagReader:
    """Reader of one rosbag2 bag.

    Args:
        path: bag directory, or one ``.mcap`` / ``.db3`` file.
        typestore: message types to deserialise with (default: ROS 2 Jazzy).
            Definitions stored in the bag for other types are added to it.
        strict: raise :class:`BagError` on any damage instead of reading what
            can be read.

    Raises:
        BagError: the path does not exist or holds no readable bag.
    """

    def __init__(self, path: Path | str, *, typestore: Typestore | None = None, strict: bool = False) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(self.path, 'no such file or directory')
        if self.path.is_file() and self.path.name == 'metadata.yaml':
            self.path = self.path.parent  # the bag it describes
        elif self.path.is_file():
            _check_storage_file(self.path)
        self.typestore = typestore if typestore is not None else jazzy_typestore()
        self.strict = strict
        self.problems: list[str] = []
        self.metadata: dict = {}
        self._reader: Reader | None = None
        self._targets: list[Path] = []
        self._salvaged: list[Salvage] = []
        self._connections: list[Connection] = []
        self._known: dict[str, bool] = {}
        self._fast: dict[str, Decoder | None] = {}
        self._meta: dict[str, str] | None = None

    # -- opening -------------------------------------------------------------
    def open(self) -> BagReader:
        """Open the bag; falls back to salvaging damaged storage files."""
        if self.path.is_dir() and not (self.path / 'metadata.yaml').exists():
            self._problem(f'{self.path}: metadata.yaml is missing; reading the storage files directly')
            targets = _storage_files(self.path)
        else:
            if self.path.is_dir():
                self.metadata = _metadata(self.path)
            targets = [self.path]
        self._targets = targets
        if len(targets) == 1:
            damaged = self._crc_problems(targets[0])
            if damaged:
                for text in damaged:
                    self._problem(text + '; reading it chunk by chunk')
                self._salvage(self._files_of(targets[0]))
            else:
                try:
                    self._reader = Reader(targets[0])
                    self._reader.open()
                    self._connections = list(self._reader.connections)
                except Exception as err:  # noqa: BLE001 - every rosbags failure goes to the salvage path
                    self._reader = None
                    self._problem(f'{targets[0]}: {err or type(err).__name__}')
                    self._salvage(self._files_of(targets[0]))
        else:
            self._salvage(targets)
        for conn in self._connections:
            if conn.msgtype not in self._known:
                self._known[conn.msgtype] = register_definition(
                    self.typestore, conn.msgtype, _format_name(conn.msgdef.format), conn.msgdef.data)
        return self

    def _crc_problems(self, target: Path) -> list[str]:
        """Whole-file CRC failures of the MCAP files of ``target``.

        The rosbags reader checks only the CRC of each chunk it decodes and
        trusts the summary that locates the chunks; checking the data and
        summary CRCs first (one sequential read) sends a damaged file to the
        record-by-record path, which checks every chunk.
        """
        try:
            files = self._files_of(target)
        except BagError:
            return []
        out = []
        for file in files:
            if file.suffix == '.mcap':
                try:
                    out += check_mcap_crcs(file)
                except OSError:
                    pass  # unreadable: the open that follows reports it
        return out

    def _files_of(self, target: Path) -> list[Path]:
        if target.is_file():
            return [target]
        names = self.metadata.get('relative_file_paths') or []
        files = [target / Path(n).name for n in names if (target / Path(n).name).exists()]
        return files or _storage_files(target)

    def _salvage(self, files: Sequence[Path]) -> None:
        next_id = 1
        self._connections, self._salvaged = [], []
        for file in files:
            try:
                got = (salvage_mcap if file.suffix == '.mcap' else salvage_sqlite3)(file)
            except (OSError, ValueError) as err:
                self._problem(f'{file}: unreadable ({err})')
                continue
            # Renumber so that connections of several files never collide.
            remap = {}
            for conn in got.connections:
                remap[conn.id] = next_id
                self._connections.append(conn._replace(id=next_id))
                next_id += 1
            got.messages = [(t, remap[c], d) for t, c, d in got.messages]
            for p in got.problems:
                self._problem(p)
            self._salvaged.append(got)
        if not self._connections:
            raise BagError(self.path, 'nothing could be read: ' + '; '.join(self.problems))
        read = sum(len(s.messages) for s in self._salvaged)
        expected = self.metadata.get('message_count')
        if isinstance(expected, int) and expected != read:
            self._problem(f'{self.path}: read {read} of the {expected} messages listed in metadata.yaml')
        else:
            self._problem(f'{self.path}: read {read} messages from the damaged storage')

    def _problem(self, text: str) -> None:
        text = ' '.join(text.split())
        self.problems.append(text)
        if self.strict:
            raise BagError(self.path, text)

    def close(self) -> None:
        """Close the storage files."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        self._salvaged = []

    def __enter__(self) -> BagReader:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- contents ------------------------------------------------------------
    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics of the bag by name (first type seen when a topic has several)."""
        out: dict[str, TopicInfo] = {}
        for conn in self._connections:
            prev = out.get(conn.topic)
            count = conn.msgcount + (prev.message_count if prev else 0)
            qos = tuple(getattr(conn.ext, 'offered_qos_profiles', ()))
            if prev is None:
                out[conn.topic] = TopicInfo(
                    conn.topic, conn.msgtype, count, qos, self._known.get(conn.msgtype, False),
                    conn.msgdef.data, _format_name(conn.msgdef.format), conn.digest)
            else:
                out[conn.topic] = TopicInfo(prev.name, prev.msgtype, count, prev.offered_qos + qos,
                                            prev.known, prev.msgdef, prev.msgdef_format, prev.type_hash)
        return out

    @property
    def start_ns(self) -> int:
        """Timestamp of the first message, ns (0 for an empty bag)."""
        return self._bounds()[0]

    @property
    def end_ns(self) -> int:
        """Timestamp of the last message, ns (0 for an empty bag)."""
        return self._bounds()[1]

    @property
    def message_count(self) -> int:
        """Messages that can be read."""
        return sum(c.msgcount for c in self._connections)

    @property
    def custom_data(self) -> dict[str, str]:
        """``custom_data`` of metadata.yaml (rosbag2 v6+), completed from the meta topic.

        Bags written with ``BagWriter(meta_topic=True)`` also hold the pairs
        as one JSON object on ``/squeal_ros/meta`` (std_msgs/String), which
        survives ``rosbags-convert`` and ``ros2 bag convert``; keys missing
        from metadata.yaml are taken from there. Empty when neither exists.
        """
        out = {str(k): str(v) for k, v in (self.metadata.get('custom_data') or {}).items()}
        if self._meta is None:
            self._meta = self._read_meta()
        for key, value in self._meta.items():
            out.setdefault(key, value)
        return out

    def _read_meta(self) -> dict[str, str]:
        info = self.topics.get(META_TOPIC)
        if info is None or info.msgtype != META_TYPE:
            return {}
        for msg in self.messages([META_TOPIC]):
            try:
                data = json.loads(getattr(msg.message, 'data', ''))
            except ValueError:
                self._problem(f'{self.path}: {META_TOPIC} does not hold a JSON object; ignored')
                return {}
            if isinstance(data, dict):
                return {str(k): str(v) for k, v in data.items()}
            break
        return {}

    def _bounds(self) -> tuple[int, int]:
        if self._reader is not None:
            if not self._reader.message_count:
                return 0, 0
            return self._reader.start_time, self._reader.end_time - 1
        stamps = [m[0] for s in self._salvaged for m in s.messages]
        return (min(stamps), max(stamps)) if stamps else (0, 0)

    def check_topics(self, topics: Iterable[str]) -> list[str]:
        """Return ``topics`` if all are in the bag.

        Raises:
            ParameterError: some topics are not in the bag (names them and
                lists the topics the bag has).
        """
        wanted = list(topics)
        have = self.topics
        missing = [t for t in wanted if t not in have]
        if missing:
            raise ParameterError('topics', missing, 'topics of ' + str(self.path) + ': ' + ', '.join(sorted(have)))
        return wanted

    def deserialize(self, rawdata: bytes, msgtype: str) -> object | None:
        """The message of ``rawdata``, or None when the type is unknown or the bytes do not decode.

        The multi-array types are decoded directly (:mod:`squeal_ros.bags.cdr`: the array a view of
        ``rawdata``, the same message as rosbags gives); bytes that decoder does not take, and every
        other type, go to the typestore's deserialiser.
        """
        if not self._known.get(msgtype, msgtype in self.typestore.fielddefs):
            return None
        if msgtype not in self._fast:
            self._fast[msgtype] = fast_decoder(self.typestore, msgtype)
        fast = self._fast[msgtype]
        if fast is not None:
            try:
                return fast(rawdata)
            except (ValueError, struct.error):
                pass   # rosbags decides, as for every other message
        try:
            return self.typestore.deserialize_cdr(rawdata, msgtype)
        except Exception:  # noqa: BLE001 - undecodable bytes stay raw
            return None

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 stop_ns: int | None = None, *, decode: bool = True) -> Iterator[BagMessage]:
        """Messages in time order.

        Args:
            topics: only these topics (all when None). Names not in the bag
                raise :class:`ParameterError`.
            start_ns: only messages at or after this time, ns.
            stop_ns: only messages before this time, ns.
            decode: deserialise known types into ``BagMessage.message``.

        A read error in the middle of the bag ends the iteration after the
        messages read so far and is added to :attr:`problems` (raised as
        :class:`BagError` in strict mode).
        """
        selected = set(self.check_topics(topics)) if topics is not None else None
        conns = [c for c in self._connections if selected is None or c.topic in selected]
        undecodable: dict[str, int] = {}
        for conn, stamp, raw in self._raw(conns, start_ns, stop_ns):
            raw = bytes(raw)   # no copy of bytes; decoded arrays may be views of it
            msg = self.deserialize(raw, conn.msgtype) if decode else None
            if decode and msg is None and self._known.get(conn.msgtype):
                undecodable[conn.topic] = undecodable.get(conn.topic, 0) + 1
            yield BagMessage(conn.topic, conn.msgtype, stamp, raw, msg)
        for topic, n in undecodable.items():
            self._problem(f'{self.path}: {n} messages on {topic} do not deserialise; kept as raw CDR')

    def _raw(self, conns: list[Connection], start_ns: int | None,
             stop_ns: int | None) -> Iterator[tuple[Connection, int, bytes]]:
        if not conns:
            return
        last: tuple[int, int] | None = None  # (timestamp, messages yielded at that timestamp)
        if self._reader is not None:
            count = 0
            try:
                for conn, stamp, raw in self._reader.messages(conns, start_ns, stop_ns):
                    count += 1
                    last = (stamp, last[1] + 1 if last and last[0] == stamp else 1)
                    yield conn, stamp, raw
                return
            except Exception as err:  # noqa: BLE001 - report, then read the rest record by record
                self._problem(f'{self.path}: read error after {count} messages '
                              f'({err or type(err).__name__}); reading the rest record by record')
            self._reader.close()
            self._reader = None
            names = {c.topic for c in conns}
            self._salvage(self._files_of(self._targets[0]))
            conns = [c for c in self._connections if c.topic in names]
        by_id = {c.id: c for c in conns}
        lo = start_ns if start_ns is not None else -(2**63)
        hi = stop_ns if stop_ns is not None else 2**63
        merged = sorted((m for s in self._salvaged for m in s.messages if m[1] in by_id and lo <= m[0] < hi),
                        key=lambda m: m[0])
        for stamp, cid, raw in merged:
            if last is not None and (stamp < last[0] or (stamp == last[0] and last[1] > 0)):
                # Already yielded by the rosbags reader before its error.
                if stamp == last[0]:
                    last = (last[0], last[1] - 1)
                continue
            yield by_id[cid], stamp, raw


def read_bag(path: Path | str, topics: Iterable[str] | None = None, *,
             typestore: Typestore | None = None) -> tuple[dict[str, TopicInfo], list[BagMessage], list[str]]:
    """Topics, every message (decoded when known) and the problems of a bag, in one call."""
    with BagReader(path, typestore=typestore) as bag:
        msgs = list(bag.messages(topics))
        return bag.topics, msgs, list(bag.problems)
