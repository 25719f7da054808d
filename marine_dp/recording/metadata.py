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
rosbag2 version 9 metadata.

``metadata.yaml``, the offered QoS profiles, and the metadata record's YAML.
"""

import os

import yaml

from marine_dp.recording.errors import BagError


ROSBAG2_VERSION = 9
ROS_DISTRO = 'jazzy'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}


def qos_profile(reliability='reliable', durability='volatile', history='keep_last', depth=0,
                deadline=None, lifespan=None, liveliness='automatic', lease=None,
                avoid_ros_namespace_conventions=False):
    """Return one offered QoS profile as rosbag2 version 9 serialises it."""
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': dict(deadline or INFINITE),
            'lifespan': dict(lifespan or INFINITE), 'liveliness': liveliness,
            'liveliness_lease_duration': dict(lease or INFINITE),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def dump_yaml(data):
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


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
        f.write(dump_yaml({'rosbag2_bagfile_information': meta}))


def offered_profiles(value, where='metadata'):
    """
    Offered QoS profiles from metadata: a YAML text (channel metadata) or a list.

    Raises
    ------
    BagError
        ``where`` (the file it came from) if the value is not YAML or not a list of
        profiles (mappings).

    """
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value) if value else []
        except yaml.YAMLError as exc:
            raise BagError(where, 'offered_qos_profiles is not YAML '
                                  f'({_first_line(exc)})') from None
    value = value or []
    if not isinstance(value, list) or not all(isinstance(q, dict) for q in value):
        raise BagError(where, f'offered_qos_profiles must be a list of profiles, got '
                              f'{type(value).__name__}')
    return value


def _first_line(exc):
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def _field(meta_path, info, key, kind, nonnegative=False):
    """Return ``info[key]`` (a dotted key) if it is a ``kind``, else raise naming it."""
    value = info
    for part in key.split('.'):
        value = value.get(part) if isinstance(value, dict) else None
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        raise BagError(meta_path, f'{key} must be {kind.__name__}, got {value!r:.40}')
    if nonnegative and value < 0:
        raise BagError(meta_path, f'{key} must be >= 0, got {value}')
    return value


def read_metadata_yaml(meta_path):
    """
    Return the ``rosbag2_bagfile_information`` of ``metadata.yaml``, checked.

    The fields this package reads are checked for their types: the storage (mcap), the
    files (names inside the bag's directory, each there), the start, duration and count,
    and per topic its name, type and message count and its offered QoS (YAML).

    Raises
    ------
    BagError
        ``meta_path`` and what is wrong: not UTF-8, not YAML, not rosbag2 metadata, or the
        field that is missing or of the wrong type.

    """
    try:
        with open(meta_path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise BagError(meta_path, f'is not YAML ({_first_line(exc)})') from None
    except UnicodeDecodeError:
        raise BagError(meta_path, 'is not UTF-8 text') from None
    except OSError as exc:
        raise BagError(meta_path, f'cannot be read ({exc.strerror or exc})') from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict) or not info:
        raise BagError(meta_path, 'is not rosbag2 metadata')
    if info.get('storage_identifier') != 'mcap':
        raise BagError(meta_path, f'storage {info.get("storage_identifier")!r:.40} is not mcap')
    directory = os.path.dirname(os.path.abspath(meta_path))
    files = _field(meta_path, info, 'relative_file_paths', list)
    if not files:
        raise BagError(meta_path, 'relative_file_paths names no file')
    for name in files:
        if not isinstance(name, str) or os.path.isabs(name) or os.path.normpath(
                name).startswith('..'):
            raise BagError(meta_path, f'relative_file_paths: {name!r:.60} is not a file name '
                                      'inside the bag')
        if not os.path.isfile(os.path.join(directory, name)):
            raise BagError(meta_path, f'names {name}, which does not exist')
    _field(meta_path, info, 'starting_time.nanoseconds_since_epoch', int)
    _field(meta_path, info, 'duration.nanoseconds', int, nonnegative=True)
    _field(meta_path, info, 'message_count', int, nonnegative=True)
    topics = info.get('topics_with_message_count', [])
    if not isinstance(topics, list):
        raise BagError(meta_path, 'topics_with_message_count must be a list')
    for i, t in enumerate(topics):
        where = f'topics_with_message_count[{i}]'
        if not isinstance(t, dict):
            raise BagError(meta_path, f'{where} must be a mapping')
        _field(meta_path, t, 'topic_metadata.name', str)
        _field(meta_path, t, 'topic_metadata.type', str)
        _field(meta_path, t, 'message_count', int, nonnegative=True)
        offered_profiles(t['topic_metadata'].get('offered_qos_profiles'), meta_path)
    return info
