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
CDR serialization by rosbags' generated code: a type's decoder and encoder from its text.

The live nodes decode their per-step inputs with it (:mod:`marine_dp.ros.serialization`);
a bag's reader and the report decode recorded messages with it, by each bag's own schemas.
"""

import contextlib
import io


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

    def fallback():
        with contextlib.redirect_stderr(io.StringIO()):  # its parser prints, then raises
            return DecoderFactory().decoder_for('cdr', schema)
    decode = cdr_decoder(schema.name, schema.data.decode('utf-8'))
    if decode is None:
        return fallback()
    other = []

    def decode_any(data):
        try:
            return decode(data)
        except Exception:  # noqa: B902 - mcap_ros2's decoder has the last word
            if not other:
                other.append(fallback())
            return other[0](data)
    return decode_any
