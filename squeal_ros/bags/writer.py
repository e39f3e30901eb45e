"""Write rosbag2 bags (MCAP by default, or sqlite3) that ROS 2 tools read.

:class:`BagWriter` wraps the ``rosbags`` writer with the layout rosbag2 Jazzy
writes: metadata version 9, serialization format ``cdr``, the offered QoS
profiles of every topic (in ``metadata.yaml``, in the sqlite3 ``topics``
table and in the MCAP channel metadata), the message definition and the
``RIHS01`` type hash of every type. It adds what a recorder needs:

- messages as raw CDR (:meth:`BagWriter.write`) or as rosbags message
  objects (:meth:`BagWriter.write_message`, see ``squeal_ros.bags.messages``);
- types the typestore does not know, with the definition the caller found
  (or none: then the bag stores an empty definition, as rosbag2 does);
- :meth:`BagWriter.checkpoint`, which makes everything written so far
  durable (sqlite3 commit, MCAP chunk flushed), so that a killed recorder
  leaves a bag that :class:`~squeal_ros.bags.reader.BagReader` reads up to
  the last checkpoint;
- the CRC-32 checksums of the MCAP format (https://mcap.dev/spec: chunk
  ``uncompressed_crc``, Data End ``data_section_crc``, Footer
  ``summary_crc``), which rosbags 0.11 writes as 0 ("not available"): with
  them a damaged chunk is detected by every MCAP reader instead of being
  decoded into wrong samples;
- a ``/squeal_ros/meta`` topic (std_msgs/String, one JSON object of the
  ``custom_data`` pairs, stamped at the first message) because
  ``rosbags-convert`` and ``ros2 bag convert`` keep the messages of a bag
  but drop its ``custom_data``.

No ROS imports here.
"""
from __future__ import annotations

import json
import shutil
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from zlib import crc32

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from squeal_ros.bags.qos import make_qos
from squeal_ros.bags.reader import META_TOPIC, META_TYPE, jazzy_typestore
from squeal_ros.validation import ParameterError, check_choice

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: Metadata version written by rosbag2 in ROS 2 Jazzy.
METADATA_VERSION = 9
#: Type hash stored when neither the typestore nor the caller knows the type
#: (rosbag2 stores an empty hash; rosbags requires a non-empty one).
UNKNOWN_HASH = 'RIHS01_' + '0' * 64
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
#: MCAP record framing: opcode (1 byte) and content length (uint64).
_RECORD_HEAD = 9
#: Offset of ``uncompressed_crc`` in a Chunk record's content (after
#: message_start_time, message_end_time, uncompressed_size: 3 x uint64).
_CHUNK_CRC_AT = 24
#: Footer record: head, summary_start, summary_offset_start, summary_crc.
_FOOTER_SIZE = _RECORD_HEAD + 8 + 8 + 4
_DATA_END_SIZE = _RECORD_HEAD + 4
_MAGIC_SIZE = 8
_CRC_BLOCK = 1 << 20


def _crc_of_range(fh, start: int, stop: int) -> int:
    """CRC-32 of bytes [start, stop) of an open binary file, read in blocks."""
    fh.seek(start)
    crc, left = 0, stop - start
    while left > 0:
        block = fh.read(min(_CRC_BLOCK, left))
        if not block:
            raise ValueError(f'file ends at byte {stop - left}, before byte {stop}')
        crc = crc32(block, crc)
        left -= len(block)
    return crc


def _with_chunk_crc(storage) -> None:
    """Make a rosbags McapWriter store the CRC-32 of each chunk's records.

    rosbags writes the chunk's ``uncompressed_crc`` as 0 and the chunk record
    straight to the file; the CRC of the uncompressed records is computed
    before the chunk is closed and patched into its field afterwards.
    """
    close_chunk = storage.close_chunk

    def close_chunk_with_crc() -> None:
        crc = crc32(storage.chunk.bio.getvalue())
        start = storage.bio.tell()
        close_chunk()
        end = storage.bio.tell()
        storage.bio.seek(start + _RECORD_HEAD + _CHUNK_CRC_AT)
        storage.bio.write(_U32.pack(crc))
        storage.bio.seek(end)

    storage.close_chunk = close_chunk_with_crc


def write_mcap_crcs(path: Path | str) -> tuple[int, int]:
    """Fill the Data End and Footer CRCs of a finished MCAP file in place.

    ``data_section_crc`` covers every byte from the start of the file (magic
    included) to the Data End record; ``summary_crc`` every byte from the
    summary start through the Footer's ``summary_offset_start`` field
    (https://mcap.dev/spec, Data End and Footer).

    Returns:
        (data_section_crc, summary_crc); summary_crc is 0 without a summary.

    Raises:
        ValueError: the file does not end with an MCAP Footer and magic.
    """
    path = Path(path)
    size = path.stat().st_size
    with path.open('r+b') as fh:
        footer_at = size - _MAGIC_SIZE - _FOOTER_SIZE
        if footer_at < _MAGIC_SIZE:
            raise ValueError(f'{path}: too short for an MCAP file')
        fh.seek(footer_at)
        footer = fh.read(_FOOTER_SIZE)
        if footer[0] != 0x02:
            raise ValueError(f'{path}: no MCAP footer at byte {footer_at}')
        summary_start = _U64.unpack_from(footer, _RECORD_HEAD)[0]
        data_end_at = (summary_start or footer_at) - _DATA_END_SIZE
        fh.seek(data_end_at)
        if fh.read(1) != b'\x0f':
            raise ValueError(f'{path}: no MCAP Data End record at byte {data_end_at}')
        data_crc = _crc_of_range(fh, 0, data_end_at)
        fh.seek(data_end_at + _RECORD_HEAD)
        fh.write(_U32.pack(data_crc))
        summary_crc = 0
        if summary_start:
            summary_crc = _crc_of_range(fh, summary_start, footer_at + _FOOTER_SIZE - 4)
            fh.seek(footer_at + _FOOTER_SIZE - 4)
            fh.write(_U32.pack(summary_crc))
    return data_crc, summary_crc


class BagWriter:
    """Writer of one new rosbag2 bag directory.

    Args:
        path: bag directory to create (must not exist unless ``overwrite``).
        storage: ``'mcap'`` (default) or ``'sqlite3'``.
        typestore: message types (default: ROS 2 Jazzy).
        custom_data: string pairs for ``metadata.yaml`` ``custom_data``.
        overwrite: delete an existing ``path`` first.
        meta_topic: also store ``custom_data`` as one JSON message on
            :data:`META_TOPIC` (transient-local, stamped at the first
            message written), where conversions keep it.

    Raises:
        ParameterError: bad storage name, or ``path`` exists.
    """

    def __init__(self, path: Path | str, *, storage: str = 'mcap', typestore: Typestore | None = None,
                 custom_data: Mapping[str, str] | None = None, overwrite: bool = False,
                 meta_topic: bool = False) -> None:
        self.path = Path(path)
        self.storage = check_choice('storage', storage, STORAGES)
        if self.path.exists():
            if not overwrite:
                raise ParameterError('output', str(self.path), 'a path that does not exist yet (or overwrite)')
            shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
        self.typestore = typestore if typestore is not None else jazzy_typestore()
        self._writer = Writer(self.path, version=METADATA_VERSION, storage_plugin=STORAGES[storage])
        custom = {str(k): str(v) for k, v in (custom_data or {}).items()}
        for key, value in custom.items():
            self._writer.set_custom_data(key, value)
        self._meta = json.dumps(custom, sort_keys=True) if meta_topic and custom else None
        self._topics: dict[str, Connection] = {}
        self._mcap_file: Path | None = None
        self._open = False

    def open(self) -> BagWriter:
        """Create the directory and the storage file."""
        self._writer.open()
        storage = self._writer.storage
        if storage is not None and hasattr(storage, 'close_chunk'):
            _with_chunk_crc(storage)
            self._mcap_file = Path(storage.path)
        self._open = True
        return self

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        # Close even on error: what was written before the error stays readable.
        self.close()

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of the topics added so far."""
        return {name: conn.msgtype for name, conn in self._topics.items()}

    def add_topic(self, topic: str, msgtype: str, *, qos: Sequence[Qos] | None = None,
                  msgdef: str | None = None, type_hash: str | None = None) -> None:
        """Declare a topic before writing to it.

        Args:
            topic: topic name.
            msgtype: message type, e.g. ``sensor_msgs/msg/Imu``.
            qos: offered QoS profiles to store (default: one reliable,
                volatile, depth 10 profile, that of a default publisher).
            msgdef: message definition in rosbag2's concatenated ``.msg``
                format, for types the typestore does not know.
            type_hash: ``RIHS01_...`` hash of the type (from the ROS graph).

        Raises:
            ParameterError: topic added twice.
        """
        if topic in self._topics:
            raise ParameterError('topic', topic, 'a topic not added yet')
        if msgtype in self.typestore.fielddefs and msgdef is None:
            msgdef_text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            rihs = type_hash or self.typestore.hash_rihs01(msgtype)
        else:
            msgdef_text = msgdef or ''
            rihs = type_hash or UNKNOWN_HASH
        self._topics[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef_text, rihs01=rihs,
            offered_qos_profiles=list(qos) if qos is not None else [make_qos()])

    def write(self, topic: str, timestamp_ns: int, rawdata: bytes | memoryview) -> None:
        """Write one serialised (CDR) message received at ``timestamp_ns`` (ns since epoch)."""
        conn = self._topics.get(topic)
        if conn is None:
            raise ParameterError('topic', topic, 'a topic added with add_topic: ' + ', '.join(self._topics))
        if self._meta is not None:
            text, self._meta = self._meta, None
            msg = self.typestore.types[META_TYPE](data=text)
            self.add_topic(META_TOPIC, META_TYPE, qos=[make_qos(transient_local=True, depth=1)])
            self._writer.write(self._topics[META_TOPIC], int(timestamp_ns),
                               self.typestore.serialize_cdr(msg, META_TYPE))
        self._writer.write(conn, int(timestamp_ns), rawdata)

    def write_message(self, topic: str, timestamp_ns: int, message: object) -> None:
        """Serialise a rosbags message object and write it; adds the topic on first use."""
        msgtype = message.__msgtype__
        if topic not in self._topics:
            self.add_topic(topic, msgtype)
        self.write(topic, timestamp_ns, self.typestore.serialize_cdr(message, msgtype))

    def checkpoint(self) -> None:
        """Make every message written so far durable on disk.

        sqlite3: commits the transaction. MCAP: closes the pending chunk and
        flushes the file (without a footer the bag is then read by the
        salvage path of :class:`~squeal_ros.bags.reader.BagReader`).
        """
        storage = self._writer.storage
        if storage is None:
            return
        # rosbags' storage writers keep their state in these attributes
        # (rosbags 0.11: Sqlite3Writer.conn, McapWriter.chunk/close_chunk/bio).
        if hasattr(storage, 'conn'):
            storage.conn.commit()
        elif hasattr(storage, 'close_chunk'):
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()

    def close(self) -> None:
        """Write the index, the summary and metadata.yaml; idempotent."""
        if self._open:
            self._open = False
            self._writer.close()
            if self._mcap_file is not None:
                write_mcap_crcs(self._mcap_file)
