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
import sys
import time

import yaml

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
    Write a rosbag2 MCAP bag of serialized (CDR) messages.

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
        Name of the MCAP file; default ``<directory name>_0.mcap``.
    existing : bool
        Write into an existing directory (repair); the file must not exist.

    Raises
    ------
    BagError
        At once, if the directory exists or cannot be created, or the file cannot be
        written (a full disk included): never a silent empty bag.

    """

    def __init__(self, directory, compression='zstd', chunk_size=1 << 20, prefixes=None,
                 open_file=None, file_name=None, existing=False):
        from mcap.writer import CompressionType, Writer
        self.directory = os.path.abspath(directory)
        self.name = os.path.basename(self.directory.rstrip(os.sep))
        self.file_name = file_name or f'{self.name}_0.mcap'
        self.path = os.path.join(self.directory, self.file_name)
        self.prefixes = prefixes
        if not existing and os.path.exists(self.directory):
            raise BagError(self.directory, 'already exists; choose a new bag directory')
        if existing and os.path.exists(self.path):
            raise BagError(self.path, 'already exists')
        try:
            if not existing:
                os.makedirs(self.directory)
            self._file = _DirectFile((open_file or (lambda p: open(p, 'xb', buffering=0)))(
                self.path))
        except OSError as exc:
            raise BagError(self.directory, f'cannot be written ({exc.strerror or exc})') from None
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 'none': CompressionType.NONE}
        if compression not in kinds:
            raise BagError(self.directory, f'compression {compression!r} is not one of '
                                           f'{sorted(kinds)}')
        self.compression = compression
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=kinds[compression])
        self._schemas = {}
        self.topics = {}  # name -> {'type', 'qos', 'hash', 'channel', 'count'}
        self.start_ns = None
        self.end_ns = None
        self.closed = False
        self._guard(lambda: self._writer.start(profile='ros2', library='marine_dp recorder'))
        self._guard(self._file.flush)

    def _guard(self, action):
        try:
            return action()
        except OSError as exc:
            raise BagError(self.path, f'write failed ({exc.strerror or exc}); the bag keeps '
                                      'the chunks written before') from None

    def add_topic(self, name, type_name, offered_qos=(), topic_type_hash=None, definition=None):
        """Register a topic (once); ``offered_qos`` is a list of :func:`qos_profile` dicts."""
        if name in self.topics:
            return
        if type_name not in self._schemas:
            text = definition if definition is not None else message_definition(
                type_name, self.prefixes)
            self._schemas[type_name] = self._guard(lambda: self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8')))
        tth = topic_type_hash
        if tth is None:
            tth = type_hash(type_name, self.prefixes)
        qos = [dict(q) for q in offered_qos]
        channel = self._guard(lambda: self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': _dump(qos) if qos else '',
                      'topic_type_hash': tth}))
        self.topics[name] = {'type': type_name, 'qos': qos, 'hash': tth, 'channel': channel,
                             'count': 0}

    def write(self, topic, data, log_time_ns, publish_time_ns=None, sequence=0):
        """Write one serialized message of a registered topic."""
        info = self.topics[topic]
        self._guard(lambda: self._writer.add_message(
            channel_id=info['channel'], log_time=int(log_time_ns), data=bytes(data),
            publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
            sequence=int(sequence or 0) & 0xFFFFFFFF))
        info['count'] += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = int(log_time_ns)
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = int(log_time_ns)

    def message_count(self):
        """Return the number of messages written."""
        return sum(t['count'] for t in self.topics.values())

    def metadata(self):
        """Return the rosbag2 metadata of what was written (without the top-level key)."""
        return bag_metadata(self.file_name, self.topics, self.start_ns, self.end_ns,
                            self.compression)

    def close(self):
        """Write the rosbag2 metadata record, the MCAP summary and metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        meta = self.metadata()
        try:
            self._guard(lambda: self._writer.add_metadata(
                'rosbag2', {'serialized_metadata': _dump(meta)}))
            self._guard(self._writer.finish)
        finally:
            self._file.close()
        write_metadata_yaml(self.directory, meta)


def bag_metadata(file_name, topics, start_ns, end_ns, compression='zstd'):
    """Build rosbag2 version 9 BagMetadata from per-topic information."""
    start = start_ns or 0
    duration = (end_ns - start_ns) if start_ns is not None else 0
    count = sum(t['count'] for t in topics.values())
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
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': int(start)},
                   'duration': {'nanoseconds': int(duration)}, 'message_count': int(count)}],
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


def _mcap_file(path):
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
            return os.path.join(path, info['relative_file_paths'][0]), info
        files = sorted(f for f in os.listdir(path) if f.endswith('.mcap'))
        if not files:
            raise BagError(path, 'is not a bag (no metadata.yaml and no .mcap file)')
        return os.path.join(path, files[0]), None
    if not os.path.exists(path):
        raise BagError(path, 'does not exist')
    return path, None


def open_bag(path):
    """
    Open a bag directory (or a bare .mcap file) for reading.

    Returns
    -------
    Bag

    Raises
    ------
    BagError
        Not a bag, not MCAP, truncated (with the advice to repair), or a schema that is
        not a ``ros2msg`` definition.

    """
    mcap_path, info = _mcap_file(path)
    return Bag(mcap_path, info)


class Bag:
    """A readable bag: its topics and types, its messages in log-time order."""

    def __init__(self, mcap_path, info=None):
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
        self.path = mcap_path
        self.info = info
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
        self.schemas = summary.schemas
        self.channels = summary.channels
        self.statistics = summary.statistics
        self.topics = {}
        for ch in self.channels.values():
            schema = self.schemas.get(ch.schema_id)
            if schema is None or schema.encoding != 'ros2msg':  # (std_msgs/Empty: no text)
                enc = None if schema is None else schema.encoding
                raise BagError(mcap_path, f'topic {ch.topic}: unknown schema (encoding {enc!r},'
                                          ' expected a ros2msg definition)')
            if ch.message_encoding != 'cdr':
                raise BagError(mcap_path, f'topic {ch.topic}: message encoding '
                                          f'{ch.message_encoding!r} is not cdr')
            self.topics[ch.topic] = schema.name

    def message_counts(self):
        """Return ``{topic: count}`` from the MCAP statistics."""
        counts = self.statistics.channel_message_counts if self.statistics else {}
        return {self.channels[cid].topic: n for cid, n in counts.items()}

    def messages(self, topics=None):
        """Yield :class:`BagMessage` in log-time order, optionally only ``topics``."""
        from mcap.reader import make_reader
        with open(self.path, 'rb') as f:
            reader = make_reader(f)
            for schema, channel, msg in reader.iter_messages(topics=topics, log_time_order=True):
                yield BagMessage(channel.topic, schema.name, msg.log_time, msg.publish_time,
                                 msg.data, schema)


# --- repair ------------------------------------------------------------------------------

def repair(path, output=None):
    """
    Rebuild a bag whose writer was killed: keep every complete chunk, close it properly.

    Reads the MCAP file record by record up to the first incomplete record and writes
    a new, closed MCAP (summary, rosbag2 metadata record) and ``metadata.yaml``.  The
    original file is kept as ``<file>.damaged`` unless ``output`` (a new bag directory)
    is given.

    Returns
    -------
    dict
        ``{'messages': n, 'topics': k, 'path': bag directory}``.

    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    mcap_path, _ = _mcap_file(path)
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
    if output is None:
        directory = os.path.dirname(mcap_path)
        os.replace(mcap_path, mcap_path + '.damaged')
        meta = os.path.join(directory, 'metadata.yaml')
        if os.path.exists(meta):
            os.replace(meta, meta + '.damaged')
        writer = BagWriter(directory, file_name=os.path.basename(mcap_path), existing=True)
    else:
        writer = BagWriter(output)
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
    return {'messages': writer.message_count(), 'topics': len(writer.topics),
            'path': writer.directory}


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
