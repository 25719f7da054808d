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
Repair of a bag whose writer was killed.

Every complete chunk is kept and the last file closed: in place, with each rebuilt file's
original kept as ``.damaged``, or into a new bag directory.
"""

import os

from marine_dp.recording.errors import BagError
from marine_dp.recording.metadata import (bag_metadata, dump_yaml, offered_profiles,
                                          write_metadata_yaml)
from marine_dp.recording.reader import bag_files, split_files, summary_of
from marine_dp.recording.writer import BagWriter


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
        paths = split_files(os.path.abspath(path))
    else:
        paths, _ = bag_files(path)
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
        try:  # a summary whose channel names a schema it lacks (a flipped byte): rebuilt
            summary = summary_of(p)
            complete[p] = all(summary.schemas.get(ch.schema_id) is not None
                              for ch in summary.channels.values())
        except BagError:
            complete[p] = False
    meta = os.path.join(target, 'metadata.yaml')
    old_meta = None  # in place: the metadata.yaml before (a rebuilt file's writer rewrites it)
    if output is None and os.path.exists(meta):
        with open(meta, 'rb') as f:
            old_meta = f.read()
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
    if old_meta is not None and old_meta != dump_yaml(
            {'rosbag2_bagfile_information': info}).encode('utf-8'):
        with open(meta + '.damaged', 'wb') as f:  # kept, unless it is the new one
            f.write(old_meta)
    write_metadata_yaml(target, info)
    return {'messages': info['message_count'], 'topics': len(info['topics_with_message_count']),
            'path': target, 'files': kept, 'rebuilt': rebuilt, 'unreadable': unreadable}


class _Bounded:
    """A file whose reads stop at its end: a record length of 2^60 reads what is there."""

    def __init__(self, f):
        self.f, self.size = f, os.fstat(f.fileno()).st_size

    def read(self, n=-1):
        left = max(0, self.size - self.f.tell())
        return self.f.read(left if n is None or n < 0 else min(n, left))

    def tell(self):
        return self.f.tell()


def _rebuild_file(mcap_path, directory, in_place):
    """Write the complete records of a truncated MCAP file as a closed file in directory."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas, channels, messages = {}, {}, []
    try:
        with open(mcap_path, 'rb') as f:
            try:
                for record in StreamReader(_Bounded(f), skip_magic=False).records:
                    # The first of a record's copies: the data section's, not the summary's.
                    if isinstance(record, Schema):
                        schemas.setdefault(record.id, record)
                    elif isinstance(record, Channel):
                        channels.setdefault(record.id, record)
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
        try:
            qos = offered_profiles(ch.metadata.get('offered_qos_profiles', ''), mcap_path)
            definition = schema.data.decode('utf-8')
        except (BagError, UnicodeDecodeError):
            continue  # a damaged channel record: its topic's messages cannot be kept
        writer.add_topic(ch.topic, schema.name, qos, ch.metadata.get('topic_type_hash', ''),
                         definition=definition)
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
        summary = summary_of(os.path.join(directory, name))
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
            schema = summary.schemas.get(ch.schema_id)
            if schema is None:
                raise BagError(os.path.join(directory, name), f'topic {ch.topic}: its schema '
                                                              f'{ch.schema_id} is not in the file')
            t = topics.setdefault(ch.topic, {
                'type': schema.name,
                'qos': offered_profiles(ch.metadata.get('offered_qos_profiles'),
                                        os.path.join(directory, name)),
                'hash': ch.metadata.get('topic_type_hash', ''), 'count': 0})
            t['count'] += counts.get(cid, 0)
    return bag_metadata(files, topics, start, end, compression)
