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
  the last checkpoint.

No ROS imports here.
"""
from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from squeal_ros.bags.qos import make_qos
from squeal_ros.bags.reader import jazzy_typestore
from squeal_ros.validation import ParameterError, check_choice

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: Metadata version written by rosbag2 in ROS 2 Jazzy.
METADATA_VERSION = 9
#: Type hash stored when neither the typestore nor the caller knows the type
#: (rosbag2 stores an empty hash; rosbags requires a non-empty one).
UNKNOWN_HASH = 'RIHS01_' + '0' * 64


class BagWriter:
    """Writer of one new rosbag2 bag directory.

    Args:
        path: bag directory to create (must not exist unless ``overwrite``).
        storage: ``'mcap'`` (default) or ``'sqlite3'``.
        typestore: message types (default: ROS 2 Jazzy).
        custom_data: string pairs for ``metadata.yaml`` ``custom_data``.
        overwrite: delete an existing ``path`` first.

    Raises:
        ParameterError: bad storage name, or ``path`` exists.
    """

    def __init__(self, path: Path | str, *, storage: str = 'mcap', typestore: Typestore | None = None,
                 custom_data: Mapping[str, str] | None = None, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.storage = check_choice('storage', storage, STORAGES)
        if self.path.exists():
            if not overwrite:
                raise ParameterError('output', str(self.path), 'a path that does not exist yet (or overwrite)')
            shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
        self.typestore = typestore if typestore is not None else jazzy_typestore()
        self._writer = Writer(self.path, version=METADATA_VERSION, storage_plugin=STORAGES[storage])
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(str(key), str(value))
        self._topics: dict[str, Connection] = {}
        self._open = False

    def open(self) -> BagWriter:
        """Create the directory and the storage file."""
        self._writer.open()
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
