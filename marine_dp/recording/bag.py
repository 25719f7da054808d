# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
rosbag2 (Jazzy) bags in MCAP: writing, reading and repair, without ROS.

A bag is a directory ``<name>/`` holding ``metadata.yaml`` (rosbag2 version 9) and
``<name>_0.mcap``, laid out as rosbag2's MCAP storage plugin writes it:

* MCAP profile ``ros2``; one schema per message type, encoding ``ros2msg``, holding the
  type's ``.msg`` text followed by every dependency (``====...`` then ``MSG: pkg/Type``),
  in the order and format of ``rosbag2_storage_mcap``'s message definition cache;
* one channel per topic, message encoding ``cdr``, channel metadata
  ``offered_qos_profiles`` (YAML, version 9 policy names) and ``topic_type_hash``
  (``RIHS01_...``);
* messages with log time = receive time (ns) and publish time = the DDS source time;
* a ``rosbag2`` metadata record with ``serialized_metadata``, the YAML of the bag
  metadata, as ``update_metadata`` writes it.

The MCAP file is written unbuffered, so every chunk that is complete is on disk: a
writer killed with SIGKILL leaves a file that :func:`repair` turns into a valid bag.
"""

import datetime
import json
import os
import re
import struct
import sys
import time

import yaml

from marine_dp.core.errors import exits_on_config_error

ROSBAG2_VERSION = 9
ROS_DISTRO = 'jazzy'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
_SEPARATOR = '=' * 80 + '\n'
_TYPE_NAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$')


class BagError(Exception):
    """A bag cannot be written or read; the message names the file and the problem."""

    def __init__(self, path, problem):
        super().__init__(f'{path}: {problem}')
        self.path = str(path)
        self.problem = problem


# --- message definitions -----------------------------------------------------------------

def share_prefixes():
    """Install prefixes to look for ``share/<pkg>/msg``: AMENT_PREFIX_PATH, then sys.prefix."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return prefixes + [sys.prefix]


def _share_file(package, sub, filename, prefixes):
    for prefix in prefixes:
        path = os.path.join(prefix, 'share', package, sub, filename)
        if os.path.exists(path):
            return path
    return None


def _split(type_name):
    m = _TYPE_NAME.match(type_name)
    if not m:
        raise BagError(type_name, 'is not a ROS message type name (pkg/msg/Type)')
    return m.group(1), m.group(2) or 'msg', m.group(3)


def _dependencies(text, package, name):
    """
    Return the sorted ``pkg/Type`` names of the non-primitive fields of a ``.msg`` text.

    rosidl_adapter's own ``.msg`` parser reads it (the one rosidl and rosbag2 build on; it
    comes with every ROS 2 install and with the ``ros`` extra); only writing a bag's schema
    needs it, reading a bag does not.
    """
    from rosidl_adapter.parser import parse_message_string
    msg = parse_message_string(package, name, text)
    return sorted({f'{f.type.pkg_name}/{f.type.type}' for f in msg.fields
                   if not f.type.is_primitive_type()})


def message_definition(type_name, prefixes=None):
    """
    Return the full ``ros2msg`` definition of ``type_name`` as rosbag2 stores it.

    The type's ``.msg`` text, then for every dependency not yet included (sorted, depth
    first) a line of 80 ``=``, ``MSG: pkg/Type`` and its text.

    Raises
    ------
    BagError
        If a ``.msg`` file is not found under any prefix.

    """
    prefixes = share_prefixes() if prefixes is None else prefixes
    seen = set()

    def load(name):
        package, sub, msg = _split(name)
        path = _share_file(package, sub, msg + '.msg', prefixes)
        if path is None:
            raise BagError(name, f'no {sub}/{msg}.msg under share/{package} of {prefixes}')
        with open(path, encoding='utf-8') as f:
            return f.read(), package, msg

    def full(name):
        text, package, msg = load(name)
        out = text
        for dep in _dependencies(text, package, msg):
            if dep not in seen:
                seen.add(dep)
                out += '\n' + _SEPARATOR + f'MSG: {dep}\n' + full(dep)
        return out

    return full(type_name)


def type_hash(type_name, prefixes=None):
    """Return the RIHS01 type description hash of ``type_name`` from its ``.json``, or ''."""
    prefixes = share_prefixes() if prefixes is None else prefixes
    package, sub, msg = _split(type_name)
    path = _share_file(package, sub, msg + '.json', prefixes)
    if path is None:
        return ''
    with open(path, encoding='utf-8') as f:
        hashes = json.load(f).get('type_hashes', [])
    full = f'{package}/{sub}/{msg}'
    for h in hashes:
        if h.get('type_name') == full:
            return h.get('hash_string', '')
    return ''


# --- QoS ---------------------------------------------------------------------------------

def qos_profile(reliability='reliable', durability='volatile', history='keep_last', depth=0,
                deadline=None, lifespan=None, liveliness='automatic', lease=None,
                avoid_ros_namespace_conventions=False):
    """Return one offered QoS profile as rosbag2 version 9 serialises it."""
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': dict(deadline or INFINITE),
            'lifespan': dict(lifespan or INFINITE), 'liveliness': liveliness,
            'liveliness_lease_duration': dict(lease or INFINITE),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def _dump(data):
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


# --- writing -----------------------------------------------------------------------------

class _DirectFile:
    """
    Pass every write straight to the OS (no Python buffer), whole.

    Not a RawIOBase on purpose: mcap's Writer wraps those in a BufferedWriter that it
    never flushes, which would hold chunks back from the disk.
    """

    def __init__(self, raw):
        self._raw = raw

    def write(self, data):
        view = memoryview(data)
        while view:
            n = self._raw.write(view)
            view = view[n:]
        return len(data)

    def tell(self):
        return self._raw.tell()

    def flush(self):
        self._raw.flush()

    def close(self):
        self._raw.close()


class BagWriter:
    """
    Write a rosbag2 MCAP bag of serialized (CDR) messages, split as rosbag2 splits.

    Parameters
    ----------
    directory : str
        The bag directory; it must not exist (as with ``ros2 bag record -o``).
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression.
    chunk_size : int
        Bytes of messages per chunk; a chunk is on disk once complete.
    prefixes : list of str, optional
        Where to find message definitions (default :func:`share_prefixes`).
    open_file : callable, optional
        ``open_file(path) -> binary file``; default an unbuffered file (tests pass
        another to reach a full disk).
    file_name : str, optional
        Name of the (first) MCAP file; default ``<directory name>_0.mcap``.
    existing : bool
        Write into an existing directory (repair); the file must not exist.
    max_bag_size : int
        Bytes (on disk) after which the next message starts a new file ``<name>_<i>.mcap``
        (rosbag2's ``max_bag_size``); 0: never.
    max_bag_duration : float
        Seconds of log time after which the next message starts a new file (rosbag2's
        ``max_bag_duration``); 0: never.

    At every split the full file is closed (summary, rosbag2 metadata record) and
    ``metadata.yaml`` is written listing every file so far, so a writer killed later
    leaves every earlier file complete and listed (:func:`repair` does the last one).

    Raises
    ------
    BagError
        At once, if the directory exists or cannot be created, or the file cannot be
        written (a full disk included): never a silent empty bag.

    """

    def __init__(self, directory, compression='zstd', chunk_size=1 << 20, prefixes=None,
                 open_file=None, file_name=None, existing=False, max_bag_size=0,
                 max_bag_duration=0.0):
        from mcap.writer import CompressionType
        self.directory = os.path.abspath(directory)
        self.name = os.path.basename(self.directory.rstrip(os.sep))
        self.prefixes = prefixes
        self._open = open_file or (lambda p: open(p, 'xb', buffering=0))
        if max_bag_size < 0 or max_bag_duration < 0:
            raise BagError(self.directory, 'max_bag_size and max_bag_duration must be >= 0')
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(round(max_bag_duration * 1e9))
        first = file_name or f'{self.name}_0.mcap'
        if not existing and os.path.exists(self.directory):
            raise BagError(self.directory, 'already exists; choose a new bag directory')
        if existing and os.path.exists(os.path.join(self.directory, first)):
            raise BagError(os.path.join(self.directory, first), 'already exists')
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 'none': CompressionType.NONE}
        if compression not in kinds:
            raise BagError(self.directory, f'compression {compression!r} is not one of '
                                           f'{sorted(kinds)}')
        try:
            if not existing:
                os.makedirs(self.directory)
        except OSError as exc:
            raise BagError(self.directory, f'cannot be written ({exc.strerror or exc})') from None
        self.compression = compression
        self._kind, self._chunk_size = kinds[compression], chunk_size
        self._definitions = {}  # type name -> message definition text
        self.topics = {}  # name -> {'type', 'qos', 'hash', 'channel', 'count'}
        self.files = []   # per file: {'path', 'start_ns', 'end_ns', 'count'}
        self.start_ns = None
        self.end_ns = None
        self.closed = False
        self._open_file(first)

    # --- files -------------------------------------------------------------------------

    @property
    def file_name(self):
        """Return the name of the file being written."""
        return self.files[-1]['path']

    @property
    def path(self):
        """Return the path of the file being written."""
        return os.path.join(self.directory, self.file_name)

    def _open_file(self, name):
        from mcap.writer import Writer
        path = os.path.join(self.directory, name)
        try:
            self._file = _DirectFile(self._open(path))
        except OSError as exc:
            raise BagError(path, f'cannot be written ({exc.strerror or exc})') from None
        self.files.append({'path': name, 'start_ns': None, 'end_ns': None, 'count': 0})
        self._writer = Writer(self._file, chunk_size=self._chunk_size, compression=self._kind)
        self._schemas = {}
        self._guard(lambda: self._writer.start(profile='ros2', library='marine_dp recorder'))
        for topic in list(self.topics):  # every topic again, in the same order (same ids)
            self._register(topic)
        self._guard(self._file.flush)

    def _close_file(self):
        meta = self.metadata()
        try:
            self._guard(lambda: self._writer.add_metadata(
                'rosbag2', {'serialized_metadata': _dump(meta)}))
            self._guard(self._writer.finish)
        finally:
            self._file.close()
        return meta

    def _split(self):
        """Close the current file, list it in metadata.yaml, start the next."""
        write_metadata_yaml(self.directory, self._close_file())
        self._open_file(f'{self.name}_{len(self.files)}.mcap')

    def _due(self, log_time_ns):
        current = self.files[-1]
        if not current['count']:
            return False
        if self.max_bag_size and self._file.tell() >= self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns
                    and log_time_ns - current['start_ns'] >= self.max_bag_duration_ns)

    # --- writing -----------------------------------------------------------------------

    def _failed(self, exc):
        """Return the BagError of a failed write (OSError ``exc``)."""
        return BagError(self.path, f'write failed ({exc.strerror or exc}); the bag keeps '
                                   'the chunks written before')

    def _guard(self, action):
        try:
            return action()
        except OSError as exc:
            raise self._failed(exc) from None

    def _register(self, name):
        t = self.topics[name]
        type_name = t['type']
        if type_name not in self._schemas:
            data = self._definitions[type_name].encode('utf-8')
            self._schemas[type_name] = self._guard(lambda: self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=data))
        t['channel'] = self._guard(lambda: self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': _dump(t['qos']) if t['qos'] else '',
                      'topic_type_hash': t['hash']}))

    def add_topic(self, name, type_name, offered_qos=(), topic_type_hash=None, definition=None):
        """Register a topic (once); ``offered_qos`` is a list of :func:`qos_profile` dicts."""
        if name in self.topics:
            return
        if type_name not in self._definitions:
            self._definitions[type_name] = definition if definition is not None else (
                message_definition(type_name, self.prefixes))
        tth = topic_type_hash
        if tth is None:
            tth = type_hash(type_name, self.prefixes)
        self.topics[name] = {'type': type_name, 'qos': [dict(q) for q in offered_qos],
                             'hash': tth, 'channel': None, 'count': 0}
        self._register(name)

    def write(self, topic, data, log_time_ns, publish_time_ns=None, sequence=0):
        """Write one serialized message of a registered topic (in a new file if one is due)."""
        log_time_ns = int(log_time_ns)
        if self._due(log_time_ns):
            self._split()
        info = self.topics[topic]
        publish = int(publish_time_ns) if publish_time_ns is not None else log_time_ns
        try:  # not through _guard: no closure per message
            self._writer.add_message(channel_id=info['channel'], log_time=log_time_ns,
                                     data=bytes(data), publish_time=publish,
                                     sequence=int(sequence or 0) & 0xFFFFFFFF)
        except OSError as exc:
            raise self._failed(exc) from None
        info['count'] += 1
        current = self.files[-1]
        current['count'] += 1
        if current['start_ns'] is None:
            current['start_ns'] = current['end_ns'] = log_time_ns
        elif log_time_ns < current['start_ns']:
            current['start_ns'] = log_time_ns
        elif log_time_ns > current['end_ns']:
            current['end_ns'] = log_time_ns
        if self.start_ns is None:
            self.start_ns = self.end_ns = log_time_ns
        elif log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        elif log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def message_count(self):
        """Return the number of messages written."""
        return sum(t['count'] for t in self.topics.values())

    def metadata(self):
        """Return the rosbag2 metadata of what was written (without the top-level key)."""
        return bag_metadata(self.files, self.topics, self.start_ns, self.end_ns,
                            self.compression)

    def close(self):
        """Write the rosbag2 metadata record, the MCAP summary and metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        write_metadata_yaml(self.directory, self._close_file())


def bag_metadata(files, topics, start_ns, end_ns, compression='zstd'):
    """
    Build rosbag2 version 9 BagMetadata from per-file and per-topic information.

    ``files``: ``[{'path', 'start_ns', 'end_ns', 'count'}]``, in order.
    """
    start = start_ns or 0
    duration = (end_ns - start_ns) if start_ns is not None else 0
    count = sum(t['count'] for t in topics.values())

    def span(f):
        s = f['start_ns']
        return {'path': f['path'],
                'starting_time': {'nanoseconds_since_epoch': int(s or 0)},
                'duration': {'nanoseconds': int(f['end_ns'] - s) if s is not None else 0},
                'message_count': int(f['count'])}
    return {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': int(duration)},
        'starting_time': {'nanoseconds_since_epoch': int(start)},
        'message_count': int(count),
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': t['type'], 'serialization_format': 'cdr',
                                'offered_qos_profiles': t['qos'],
                                'type_description_hash': t['hash']},
             'message_count': int(t['count'])}
            for name, t in topics.items()],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [span(f) for f in files],
        'custom_data': {'recorder': 'marine_dp', 'chunk_compression': compression},
        'ros_distro': ROS_DISTRO,
    }


def write_metadata_yaml(directory, meta):
    """Write ``metadata.yaml`` with the ``rosbag2_bagfile_information`` key."""
    path = os.path.join(directory, 'metadata.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        f.write(_dump({'rosbag2_bagfile_information': meta}))


def default_bag_name(prefix='marine_dp'):
    """Return ``<prefix>_YYYY_MM_DD-HH_MM_SS``, as rosbag2 names bags."""
    return datetime.datetime.now().strftime(f'{prefix}_%Y_%m_%d-%H_%M_%S')


# --- reading -----------------------------------------------------------------------------

class BagMessage:
    """One message of a bag: topic, type, log/publish time (ns), CDR data, schema."""

    __slots__ = ('topic', 'type', 'log_time', 'publish_time', 'data', 'schema')

    def __init__(self, topic, type_name, log_time, publish_time, data, schema):
        self.topic, self.type, self.log_time = topic, type_name, log_time
        self.publish_time, self.data, self.schema = publish_time, data, schema


def _mcap_files(path):
    """Return ``([mcap paths, in order], metadata or None)`` of a bag directory or a file."""
    path = os.path.abspath(path)
    if os.path.isdir(path):
        meta = os.path.join(path, 'metadata.yaml')
        if os.path.exists(meta):
            with open(meta, encoding='utf-8') as f:
                info = (yaml.safe_load(f) or {}).get('rosbag2_bagfile_information')
            if not info:
                raise BagError(meta, 'is not rosbag2 metadata')
            if info.get('storage_identifier') != 'mcap':
                raise BagError(meta, f'storage {info.get("storage_identifier")!r} is not mcap')
            return [os.path.join(path, f) for f in info['relative_file_paths']], info
        files = _split_files(path)
        if not files:
            raise BagError(path, 'is not a bag (no metadata.yaml and no .mcap file)')
        return files, None
    if not os.path.exists(path):
        raise BagError(path, 'does not exist')
    return [path], None


def _split_files(directory):
    """Return the directory's ``.mcap`` files in split order (``<name>_<i>.mcap`` by i)."""
    def order(name):
        stem = name[:-len('.mcap')]
        index = stem.rsplit('_', 1)[-1]
        return (0, int(index), name) if index.isdigit() else (1, 0, name)
    names = sorted((f for f in os.listdir(directory) if f.endswith('.mcap')), key=order)
    return [os.path.join(directory, f) for f in names]


def open_bag(path):
    """
    Open a bag directory (or a bare .mcap file) for reading; a split bag as one.

    Returns
    -------
    Bag

    Raises
    ------
    BagError
        Not a bag, not MCAP, truncated (with the advice to repair), or a schema that is
        not a ``ros2msg`` definition.

    """
    paths, info = _mcap_files(path)
    return Bag(paths, info)


def _summary(mcap_path):
    """Return the MCAP header and summary of one file (BagError if it has none)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    try:
        with open(mcap_path, 'rb') as f:
            if f.read(8) != b'\x89MCAP0\r\n':
                raise BagError(mcap_path, 'is not an MCAP file (bad magic)')
            f.seek(0)
            reader = make_reader(f)
            header = reader.get_header()
            summary = reader.get_summary()
    except McapError as exc:
        raise BagError(mcap_path, f'is truncated or corrupt ({exc}); '
                                  'run `marine_dp_bag repair` on the bag') from None
    except OSError as exc:
        raise BagError(mcap_path, f'cannot be read ({exc.strerror or exc})') from None
    if summary is None:
        raise BagError(mcap_path, 'has no summary (the writer did not close it: truncated);'
                                  ' run `marine_dp_bag repair` on the bag')
    if header.profile != 'ros2':
        raise BagError(mcap_path, f'MCAP profile {header.profile!r} is not ros2')
    return summary


class Bag:
    """
    A readable bag, one file or split into several: topics, types, messages in log time.

    ``channels`` and ``schemas`` are the MCAP records (a topic's from the first file that
    has it); ``definitions`` maps each topic to its message definition text.
    """

    def __init__(self, mcap_paths, info=None):
        from types import SimpleNamespace
        self.paths = [mcap_paths] if isinstance(mcap_paths, str) else list(mcap_paths)
        self.path = self.paths[0]
        self.info = info
        self.schemas, self.channels, self.topics, self.definitions = {}, {}, {}, {}
        self._counts = {}
        start = end = None
        total = 0
        for path in self.paths:
            summary = _summary(path)
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                if schema is None or schema.encoding != 'ros2msg':  # (std_msgs/Empty: no text)
                    enc = None if schema is None else schema.encoding
                    raise BagError(path, f'topic {ch.topic}: unknown schema (encoding {enc!r},'
                                         ' expected a ros2msg definition)')
                if ch.message_encoding != 'cdr':
                    raise BagError(path, f'topic {ch.topic}: message encoding '
                                         f'{ch.message_encoding!r} is not cdr')
                if ch.topic not in self.topics:
                    self.topics[ch.topic] = schema.name
                    self.definitions[ch.topic] = schema.data.decode('utf-8')
                    self.channels[cid] = ch
                    self.schemas[schema.id] = schema
            stats = summary.statistics
            if stats is not None and stats.message_count:
                total += stats.message_count
                start = stats.message_start_time if start is None else min(
                    start, stats.message_start_time)
                end = stats.message_end_time if end is None else max(end, stats.message_end_time)
                for cid, n in stats.channel_message_counts.items():
                    topic = summary.channels[cid].topic
                    self._counts[topic] = self._counts.get(topic, 0) + n
        self.statistics = SimpleNamespace(message_count=total, message_start_time=start or 0,
                                          message_end_time=end or 0)

    def message_counts(self):
        """Return ``{topic: count}`` from the MCAP statistics of every file."""
        return dict(self._counts)

    def messages(self, topics=None):
        """Yield :class:`BagMessage` in log-time order across files (only ``topics``, if given)."""
        import heapq
        streams = [self._file_messages(p, topics) for p in self.paths]
        if len(streams) == 1:
            yield from streams[0]
            return
        yield from heapq.merge(*streams, key=lambda m: m.log_time)

    def decoded(self, topics=None):
        """
        Yield ``(BagMessage, message)`` in log-time order, each decoded by its own schema.

        The decoder is rosbags' (a type store built from the bag's own definitions, so a
        type this package does not know is read as it was recorded); about three times
        faster than mcap_ros2's, which is what a definition rosbags cannot parse falls
        back to.  A message is then rosbags' dataclass of the type: the fields of the
        definition, numpy arrays for arrays of numbers, ``int`` for ``byte``.
        """
        decoders = {}  # one per schema: topics of one type share it
        for m in self.messages(topics):
            dec = decoders.get(m.schema.id)
            if dec is None:
                dec = decoders[m.schema.id] = schema_decoder(m.schema)
            yield m, dec(m.data)

    @staticmethod
    def _file_messages(path, topics):
        """
        Yield one file's messages in log-time order, ties in file order (mcap's order).

        Chunk by chunk in file order: a message waits in a heap keyed ``(log time, place in
        the file)`` only until no later chunk can hold an earlier one (the chunk indexes'
        start times), so a file written in log-time order streams through, chunk by chunk,
        and any other comes out as mcap's ``log_time_order`` reader gives it (its heap
        compares in Python and is most of a read's time).  A file without chunk indexes is
        mcap's reader's.
        """
        import heapq
        from mcap.data_stream import ReadDataStream
        from mcap.reader import make_reader
        from mcap.records import Chunk
        with open(path, 'rb') as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or not summary.chunk_indexes:
                for schema, channel, msg in reader.iter_messages(topics=topics):
                    yield BagMessage(channel.topic, schema.name, msg.log_time,
                                     msg.publish_time, msg.data, schema)
                return
            wanted = {cid: (ch.topic, summary.schemas.get(ch.schema_id))
                      for cid, ch in summary.channels.items()
                      if topics is None or ch.topic in topics}
            chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            later = [None] * len(chunks)  # the earliest start time of the chunks after each
            for i in range(len(chunks) - 2, -1, -1):
                start = chunks[i + 1].message_start_time
                later[i] = start if later[i + 1] is None else min(start, later[i + 1])
            waiting, n = [], 0
            for chunk_index, bound in zip(chunks, later):
                offsets = chunk_index.message_index_offsets
                if not offsets or any(cid in wanted for cid in offsets):  # else none wanted
                    f.seek(chunk_index.chunk_start_offset + 1 + 8)
                    chunk = Chunk.read(ReadDataStream(f))
                    for record in _chunk_messages(path, chunk_index, chunk, wanted):
                        heapq.heappush(waiting, (record[0], n, record))
                        n += 1
                while waiting and (bound is None or waiting[0][0] <= bound):
                    log_time, _, (_, channel_id, publish_time, data) = heapq.heappop(waiting)
                    topic, schema = wanted[channel_id]
                    yield BagMessage(topic, schema.name, log_time, publish_time, data, schema)


_RECORD = struct.Struct('<BQ')  # an MCAP record's opcode and length
_MESSAGE = struct.Struct('<HIQQ')  # a Message's channel id, sequence, log and publish time
_MESSAGE_OPCODE = 0x05


def _chunk_messages(path, chunk_index, chunk, wanted):
    """
    Return ``[(log time, channel id, publish time, data)]`` of a chunk's messages on ``wanted``.

    The chunk's records are scanned in place (the opcode, the length and, for a Message, the
    channel id): a message of another channel costs one ``struct`` call, where mcap's
    ``breakup_chunk`` builds every record of the chunk (a bag's /clock and diagnostics too)
    field by field, most of a read's time.  Decompressed by mcap (zstd, lz4 or none).
    """
    from mcap.stream_reader import get_chunk_data_stream
    stream, size = get_chunk_data_stream(chunk)
    buf = stream.read(size)
    out, pos, record, message = [], 0, _RECORD.unpack_from, _MESSAGE.unpack_from
    while pos < size:
        if pos + 9 > size:
            raise BagError(path, f'the chunk at byte {chunk_index.chunk_start_offset} ends '
                                 'inside a record header')
        opcode, length = record(buf, pos)
        pos += 9
        if pos + length > size:
            raise BagError(path, f'the chunk at byte {chunk_index.chunk_start_offset} has a '
                                 f'record of {length} bytes past its end')
        if opcode == _MESSAGE_OPCODE:
            if length < 22:
                raise BagError(path, f'the chunk at byte {chunk_index.chunk_start_offset} has '
                                     f'a message record of {length} bytes (under 22)')
            channel_id, _, log_time, publish_time = message(buf, pos)
            if channel_id in wanted:
                out.append((log_time, channel_id, publish_time, buf[pos + 22:pos + length]))
        pos += length
    return out


def cdr_decoder(type_name, definition):
    """
    Return ``decode(cdr bytes) -> message`` of ``type_name`` by rosbags, or None.

    ``definition``: the type's full ``ros2msg`` text (:func:`message_definition`, or an
    MCAP schema's).  The decoder is rosbags' generated deserializer of a type store built
    from that text alone; None if rosbags cannot parse it.  A message is rosbags'
    dataclass of the type: the fields of the definition, ``float``/``int``/``str`` for
    single values, numpy arrays for arrays of numbers, ``int`` for ``byte``.
    """
    codec = cdr_codec(type_name, definition)
    return None if codec is None else codec[0]


def cdr_codec(type_name, definition):
    """
    Return ``(decode, encode)`` of ``type_name`` by rosbags, or None (see :func:`cdr_decoder`).

    ``encode(message) -> bytes`` is rosbags' generated serializer of the same type store
    (little-endian CDR, zero padding).
    """
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores, TypesysError
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(definition, type_name))
    except TypesysError:
        return None
    return (lambda data: store.deserialize_cdr(data, type_name),
            lambda msg: bytes(store.serialize_cdr(msg, type_name)))


def schema_decoder(schema):
    """
    Return ``decode(cdr bytes) -> message`` for an MCAP ros2msg ``schema``.

    rosbags' (:func:`cdr_decoder`); mcap_ros2's where rosbags cannot parse the definition,
    and for a message rosbags refuses (rosbags allows at most 3 bytes after a message's
    end, where rclpy's ``serialize_message`` can leave 8).
    """
    from mcap_ros2.decoder import DecoderFactory
    decode = cdr_decoder(schema.name, schema.data.decode('utf-8'))
    if decode is None:
        return DecoderFactory().decoder_for('cdr', schema)
    other = []

    def decode_any(data):
        try:
            return decode(data)
        except Exception:  # noqa: B902 - mcap_ros2's decoder has the last word
            if not other:
                other.append(DecoderFactory().decoder_for('cdr', schema))
            return other[0](data)
    return decode_any


# --- repair ------------------------------------------------------------------------------

def repair(path, output=None):
    """
    Rebuild a bag whose writer was killed: every complete file kept, the last one closed.

    Each MCAP file of the bag (all ``<name>_<i>.mcap`` of a split bag, listed in
    metadata.yaml or not) that has its summary is kept as it is; one that does not (the
    file being written when the writer died) is read record by record up to the first
    incomplete record and written again, closed (summary, rosbag2 metadata record), so
    it keeps every complete chunk.  ``metadata.yaml`` is then written anew from the files.
    In place, a rebuilt file's original is kept as ``<file>.damaged`` (and the old
    metadata.yaml as ``metadata.yaml.damaged``); with ``output`` (a new bag directory) the
    bag is written there and nothing is changed.

    Returns
    -------
    dict
        ``{'messages': n, 'topics': k, 'path': bag directory, 'files': [names],
        'rebuilt': [names], 'unreadable': [names]}``; an unreadable file (not one complete
        record) is left out of the bag (in place: renamed ``.damaged``).

    """
    import shutil
    if os.path.isdir(path):
        paths = _split_files(os.path.abspath(path))
    else:
        paths, _ = _mcap_files(path)
    if not paths:
        raise BagError(path, 'is not a bag (no .mcap file)')
    directory = os.path.dirname(paths[0])
    target = directory if output is None else os.path.abspath(output)
    if output is not None:
        if os.path.exists(target):
            raise BagError(target, 'already exists; choose a new bag directory')
        os.makedirs(target)
    complete = {}
    for p in paths:
        try:
            _summary(p)
            complete[p] = True
        except BagError:
            complete[p] = False
    meta = os.path.join(target, 'metadata.yaml')
    if output is None and os.path.exists(meta) and not all(complete.values()):
        os.replace(meta, meta + '.damaged')
    kept, rebuilt, unreadable = [], [], []
    for p in paths:
        name = os.path.basename(p)
        if complete[p]:
            if output is not None:
                shutil.copyfile(p, os.path.join(target, name))
        else:
            try:
                _rebuild_file(p, target, in_place=output is None)
            except BagError:
                if len(paths) == 1:
                    raise
                unreadable.append(name)
                if output is None:
                    os.replace(p, p + '.damaged')
                continue
            rebuilt.append(name)
        kept.append(name)
    info = metadata_of_files(target, kept)
    write_metadata_yaml(target, info)
    return {'messages': info['message_count'], 'topics': len(info['topics_with_message_count']),
            'path': target, 'files': kept, 'rebuilt': rebuilt, 'unreadable': unreadable}


def _rebuild_file(mcap_path, directory, in_place):
    """Write the complete records of a truncated MCAP file as a closed file in directory."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas, channels, messages = {}, {}, []
    try:
        with open(mcap_path, 'rb') as f:
            try:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        messages.append(record)
            except Exception as exc:  # noqa: B902 - any decode error marks the truncation
                if not channels:
                    raise BagError(mcap_path, f'holds no complete chunk ({exc})') from None
    except OSError as exc:
        raise BagError(mcap_path, f'cannot be read ({exc.strerror or exc})') from None
    name = os.path.basename(mcap_path)
    if in_place:
        os.replace(mcap_path, mcap_path + '.damaged')
    writer = BagWriter(directory, file_name=name, existing=True)
    by_channel = {}
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        if schema is None:
            continue
        qos_text = ch.metadata.get('offered_qos_profiles', '')
        writer.add_topic(ch.topic, schema.name, (yaml.safe_load(qos_text) if qos_text else []),
                         ch.metadata.get('topic_type_hash', ''),
                         definition=schema.data.decode('utf-8'))
        by_channel[cid] = ch.topic
    messages.sort(key=lambda m: m.log_time)
    for m in messages:
        if m.channel_id in by_channel:
            writer.write(by_channel[m.channel_id], m.data, m.log_time, m.publish_time, m.sequence)
    writer.close()


def metadata_of_files(directory, names):
    """Return the rosbag2 metadata of the closed MCAP files ``names`` of a bag directory."""
    files, topics = [], {}
    start = end = None
    compression = 'none'
    for name in names:
        summary = _summary(os.path.join(directory, name))
        stats = summary.statistics
        count = stats.message_count if stats else 0
        f_start = stats.message_start_time if count else None
        f_end = stats.message_end_time if count else None
        files.append({'path': name, 'start_ns': f_start, 'end_ns': f_end, 'count': count})
        if count:
            start = f_start if start is None else min(start, f_start)
            end = f_end if end is None else max(end, f_end)
        for index in summary.chunk_indexes:
            compression = index.compression or compression
        counts = stats.channel_message_counts if stats else {}
        for cid, ch in summary.channels.items():
            t = topics.setdefault(ch.topic, {
                'type': summary.schemas[ch.schema_id].name,
                'qos': _profiles(ch.metadata.get('offered_qos_profiles')),
                'hash': ch.metadata.get('topic_type_hash', ''), 'count': 0})
            t['count'] += counts.get(cid, 0)
    return bag_metadata(files, topics, start, end, compression)


def _size_text(n):
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024


def _time_text(ns):
    sec, nsec = divmod(int(ns), 1_000_000_000)
    local = time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))
    return f'{local}.{nsec:09d} ({sec}.{nsec:09d})'


def _profiles(value):
    """Offered QoS profiles from metadata: a YAML text (channel metadata) or a list."""
    if isinstance(value, str):
        value = yaml.safe_load(value) if value else []
    return value or []


def _qos_text(profiles):
    if not profiles:
        return 'unknown'
    return '; '.join(f"{p.get('reliability')}, {p.get('durability')}, {p.get('history')} "
                     f"{p.get('depth')}" for p in profiles)


def info_text(bag):
    """
    Describe a bag as ``ros2 bag info`` does, line for line, plus each topic's offered QoS.

    From metadata.yaml where there is one (as rosbag2 reads it), else from the MCAP
    summary: files, bag size, storage id, ROS distro, duration, start and end, message
    count, and per topic its type, count and serialization format.
    """
    directory = os.path.dirname(bag.path)
    info = bag.info or {}
    files = info.get('relative_file_paths') or [os.path.basename(bag.path)]
    size = sum(os.path.getsize(os.path.join(directory, f)) for f in files
               if os.path.exists(os.path.join(directory, f)))
    stats = bag.statistics
    if info:
        start = info['starting_time']['nanoseconds_since_epoch']
        duration = info['duration']['nanoseconds']
        total = info['message_count']
        topics = [(t['topic_metadata']['name'], t['topic_metadata']['type'], t['message_count'],
                   t['topic_metadata'].get('serialization_format', 'cdr'),
                   _profiles(t['topic_metadata'].get('offered_qos_profiles')))
                  for t in info.get('topics_with_message_count', [])]
    else:
        start = stats.message_start_time if stats else 0
        duration = (stats.message_end_time - start) if stats else 0
        total = stats.message_count if stats else 0
        counts = bag.message_counts()
        topics = []
        for ch in bag.channels.values():
            topics.append((ch.topic, bag.topics[ch.topic], counts.get(ch.topic, 0),
                           ch.message_encoding,
                           _profiles(ch.metadata.get('offered_qos_profiles'))))
    width = 19
    lines = [f'{"Files:":{width}}' + f'\n{"":{width}}'.join(files),
             f'{"Bag size:":{width}}{_size_text(size)}',
             f'{"Storage id:":{width}}{info.get("storage_identifier", "mcap")}',
             f'{"ROS Distro:":{width}}{info.get("ros_distro", "unknown")}',
             f'{"Duration:":{width}}{duration // 1_000_000_000}.{duration % 1_000_000_000:09d}s',
             f'{"Start:":{width}}{_time_text(start)}',
             f'{"End:":{width}}{_time_text(start + duration)}',
             f'{"Messages:":{width}}{total}']
    rows = [f'Topic: {name} | Type: {type_name} | Count: {count} | Serialization Format: '
            f'{fmt}' for name, type_name, count, fmt, _ in sorted(topics)]
    lines.append(f'{"Topic information:":{width}}' + f'\n{"":{width}}'.join(rows))
    lines.append(f'{"QoS offered:":{width}}' + f'\n{"":{width}}'.join(
        f'{name}: {_qos_text(qos)}' for name, _, _, _, qos in sorted(topics)))
    return '\n'.join(lines)


@exits_on_config_error('marine_dp_bag')
def main(argv=None):
    """``marine_dp_bag info|repair BAG``: describe a bag, or repair a killed one."""
    import argparse
    parser = argparse.ArgumentParser(description='rosbag2 MCAP bags of marine_dp')
    sub = parser.add_subparsers(dest='command', required=True)
    sub.add_parser('info', help='what ros2 bag info shows').add_argument('bag')
    rp = sub.add_parser('repair', help='rebuild a bag whose recorder was killed')
    rp.add_argument('bag')
    rp.add_argument('--output', help='write the repaired bag here instead of in place')
    args = parser.parse_args(argv)
    try:
        if args.command == 'repair':
            result = repair(args.bag, args.output)
            print(f'repaired {result["path"]}: {result["messages"]} messages on '
                  f'{result["topics"]} topics')
            return 0
        print(info_text(open_bag(args.bag)))
        return 0
    except BagError as exc:
        print(f'marine_dp_bag: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
