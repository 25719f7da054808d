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
What the nodes share: messages to and from the core, input checks, parameters.

Every conversion between the model's frames (NED world, FRD body) and the wire goes
through :mod:`marine_dp.core.kinematics`; this module only packs and unpacks messages.
Times are integer nanoseconds, so that lockstep stamps are exact.
"""

import functools
import math
import operator
import signal
import struct
import time
import weakref

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (PointStamped, PoseWithCovarianceStamped, Transform, Twist,
                               TwistWithCovarianceStamped, Vector3Stamped, WrenchStamped)
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Empty, Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from marine_dp.core import kinematics as kin
from marine_dp.core.errors import ConfigError
from marine_dp.core import safety
from marine_dp.core.params import (default_config, paper_section, SCHEMAS, unknown_message,
                                   validate)
from marine_dp.recording.layout import (
    field_path as _field_path, field_steps, locate, MARK_NANOSEC as _MARK_NANOSEC,
    MARK_SEC as _MARK_SEC, marker as _marker, NotLocated as _NotLocated, place as _place,
    resolve as _resolve)
from marine_dp.recording.replay import stamp_to_ns, time_ns  # noqa: F401 - ros_io's names
from marine_dp.ros import rclpy_private, signal_state
from marine_dp.runtime.inputs import (  # noqa: F401 - the nodes' names for them
    ACHIEVED_TOPIC, DISTURBANCE_TOPIC, GNSS_TOPIC, GROUND_TRUTH_TOPIC, IMU_TOPIC, InputError,
    FEEDFORWARD_TOPIC, ODOM_TOPIC, REFERENCE_TOPIC, seconds_to_ns, SENSOR_STEP_TOPIC,
    VELOCITY_TOPIC, WAVE_TOPIC, WIND_TOPIC, WRENCH_TOPIC)
from marine_dp.runtime.logs import LogThrottle

#: The nodes' publishers: reliable, and a writer history of 1000 samples to resend from to a
#: subscriber that falls behind; a lockstep vessel_sim keeps within ``recorder_window``
#: (200) steps of a recorder (docs/recording.md: "A lockstep run waits for the recorder").
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)

#: The nodes' per-step subscriptions: reliable, deep enough that a burst is never dropped by
#: the history, and no deeper (a controller does not keep seconds of stale odometry).
INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)

#: The simulator's end-of-run message: kept for late joiners, reliable.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)

#: std_msgs/Empty from vessel_sim when its run reached ``duration``.
SIMULATION_DONE_TOPIC = 'simulation_done'

#: std_msgs/Header from each recorder that records /clock or a stamped topic it waits for
#: (odom, wrench): the stamp through which it has written those it records (-1 ns before the
#: first step), frame_id its progress_id.  A lockstep vessel_sim waits for it
#: (``recorder_window``), as does a lockstep replay (``marine_dp_player --lockstep``).
RECORDER_PROGRESS_TOPIC = 'recorder_progress'

#: recorder_progress: reliable, the last reports kept for a simulator that joins later
#: (several recorders may publish it).
PROGRESS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          history=HistoryPolicy.KEEP_LAST)

#: How far a quaternion's norm may be from 1 before the message is refused.
QUATERNION_TOLERANCE = 1e-3


# --- taking messages serialized ----------------------------------------------------------

def type_name_of(msg_type):
    """Return ``pkg/msg/Type`` of an rclpy message class."""
    package, sub = msg_type.__module__.split('.')[:2]
    return f'{package}/{sub}/{msg_type.__name__}'


@functools.lru_cache(maxsize=None)
def _cdr_codec(msg_type):
    """Return rosbags' ``(decode, encode)`` of ``msg_type`` from its installed definition."""
    from marine_dp.recording.bag import BagError, cdr_codec, message_definition
    name = type_name_of(msg_type)
    try:
        return cdr_codec(name, message_definition(name))
    except (BagError, ImportError):  # no .msg files installed, or no rosbags: rclpy's
        return None


@functools.lru_cache(maxsize=None)
def _default_cdr(msg_type):
    """Return a default ``msg_type`` message serialized by rclpy."""
    from rclpy.serialization import serialize_message
    return serialize_message(msg_type())


class Conversion:
    """
    A message's conversion into what a runtime takes, in two parts (read from bytes too).

    The parts let :class:`SerializedInput` read a message's values from its bytes.
    ``structure(msg, *args)`` checks what stays the same from one message to the next of a
    stream (frame ids, the number of points, their ``time_from_start``) and returns
    ``(fields, constant)``: the paths of the float64 fields the value is made of
    (``'pose.pose.position.x'``, ``'points[3].transforms[0].rotation.w'``) and what else the
    value needs of the message.  ``values(stamp_ns, values, constant, *args)`` checks the
    fields' values and returns the value.  Called on a message, a Conversion checks its
    stamp (at ``stamp``, :func:`check_stamp`), then runs both parts; that is the whole
    conversion, and the only one.

    Raises
    ------
    InputError
        As its parts do.

    """

    def __init__(self, what, stamp, structure, values):
        self.what = what
        self._stamp = field_steps(stamp)
        self.structure, self.values = structure, values

    def convert(self, msg, args):
        """Return ``(stamp ns, value, fields, constant)`` of a message (see the class)."""
        ns = check_stamp(_resolve(msg, self._stamp), self.what)
        fields, constant = self.structure(msg, *args)
        values = _reader(tuple(fields))(msg)
        return ns, self.values(ns, values, constant, *args), fields, constant

    def __call__(self, msg, *args):
        """Return the value of ``msg`` (rclpy's or rosbags' message)."""
        return self.convert(msg, args)[1]


@functools.lru_cache(maxsize=64)
def _paths(fields):
    return [_field_path(f) for f in fields]


@functools.lru_cache(maxsize=64)
def _reader(fields):
    """
    Return ``read(msg) -> [value of each field]``, the fields' attribute paths compiled.

    ``read`` is one generated expression (``[m.pose.pose.position.x, ...]``), as fast as
    attribute access written out; a path's steps are checked to be names and indexes.
    """
    terms = []
    for steps, name in _paths(fields):
        term = 'm'
        for step in steps + (name,):
            if isinstance(step, int):
                term += f'[{step:d}]'
            elif step.isidentifier():
                term += f'.{step}'
            else:
                raise ValueError(f'{step!r} is not a field name')
        terms.append(term)
    return eval(f'lambda m: [{", ".join(terms)}]', {})  # noqa: S307 - names checked above


def _getter(indexes):
    """Return ``f(sequence) -> tuple`` of the entries at ``indexes`` (a tuple, always)."""
    if not indexes:
        return lambda values: ()
    if len(indexes) == 1:
        i = indexes[0]
        return lambda values: (values[i],)
    return operator.itemgetter(*indexes)


class _Layout:
    """
    Where the stamp and the float64 fields lie in the bytes of one stream's messages.

    Learned from one message (``data``) that its Conversion accepted: rosbags serializes the
    decoded message once with a marker in the stamp and in every float64 field, each its
    own value, which gives each one's place (CDR places a field by the message's
    structure alone: the lengths of its strings and arrays).  What lies between them
    (frame ids, array lengths, joint names, ``time_from_start``, padding) is kept as the
    bytes ``data`` holds there.  A message of the same length whose bytes there are the
    same has the structure the Conversion accepted, and its stamp and fields are read in
    one ``struct`` call.

    Raises
    ------
    _NotLocated
        If a marker is not found exactly once (a float32 field, a type rosbags writes
        otherwise): messages that match no other layout of their length are then decoded
        whole.

    """

    def __init__(self, data, msg, encode, convert, args, fields, constant):
        at_stamp, leaves, at_leaf = locate(data, msg, encode, convert._stamp)
        items = sorted([(at_stamp, 'stamp')] + [(at, i) for i, at in enumerate(at_leaf)])
        fmt, index, where, constants, end = ['<'], 0, {}, [], 0
        for at, what in items:
            if at < end:
                raise _NotLocated
            if at > end:  # the bytes in between, as they are
                fmt.append(f'{at - end}s')
                constants.append(index)
                index += 1
            where[what] = index
            fmt.append('iI' if what == 'stamp' else 'd')
            index += 2 if what == 'stamp' else 1
            end = at + 8
        if end < len(data):
            fmt.append(f'{len(data) - end}s')
            constants.append(index)
        self.unpack = struct.Struct(''.join(fmt)).unpack_from
        self.constants = _getter(constants)
        self.expected = self.constants(self.unpack(data))
        self.stamp = where['stamp']
        leaf = {path: i for i, path in enumerate(leaves)}
        try:
            self.values = _getter([where[leaf[steps + (name,)]]
                                   for steps, name in _paths(tuple(fields))])
        except KeyError:  # a field that is not a float64 here
            raise _NotLocated from None
        self.convert, self.args, self.constant = convert, args, constant


class _NoLayout:
    """The place of a layout that could not be learned: it matches no message."""

    convert = None


_NO_LAYOUT = _NoLayout()


class SerializedInput:
    """
    Decode the CDR bytes of one message type, for a subscription that takes them raw.

    The nodes' per-step subscriptions (odometry, reference, wrench, thruster command,
    /clock) take their messages serialized (``raw=True``) and decode them here: rosbags'
    generated deserializer, built from the type's installed ``.msg`` definition (what the
    publisher serialized by), is three to four times faster than rclpy's conversion
    (docs/performance.md).  The message has the type's field names (rosbags' dataclass: float,
    int and str values, numpy arrays for arrays of numbers).  Bytes rosbags refuses go to
    rclpy's ``deserialize_message``, so what is accepted is what rclpy accepts (rosbags
    refuses more than 3 bytes after the message, which rclpy's own ``serialize_message``
    leaves after an empty array of doubles).  rclpy decodes everything where rosbags is not
    installed (a colcon build whose pip dependencies are missing) or cannot read the
    definition.

    A stream converted by a :class:`Conversion` is read faster still: once a message is
    accepted, the places of its stamp and float64 fields are learned (:class:`_Layout`; up
    to ``LEARN`` layouts for each length of message, one for each message that matched
    none before), and a later message whose other bytes are those of a layout is read by
    one ``struct`` call and converted by the Conversion's ``values`` (docs/nodes.md, The nodes:
    "Messages read by layout").  Any other message is decoded whole, as above.

    Raises
    ------
    InputError
        'malformed', if the bytes do not decode as the type (the message is dropped and
        counted by the input's monitor, as any other bad message).

    """

    #: How many layouts are learned for each length of message.
    LEARN = 3

    def __init__(self, msg_type):
        self.msg_type = msg_type
        self.type_name = type_name_of(msg_type)
        codec = _cdr_codec(msg_type)
        self._decode, self._encode = (None, None) if codec is None else codec
        self._layouts = {}  # message length -> [_Layout]
        self.read_fast = 0  # messages read by a layout
        # rosbags generates the type's code on first use (about 20 ms for the decoder, 0.1 ms
        # more for the encoder's first call): now, at start, not on the first message.
        warm = self(_default_cdr(msg_type))
        if self._encode is not None and hasattr(warm, '__msgtype__'):
            self._encode(warm)

    def take(self, monitor, data, convert, *args):
        """
        Return ``convert(message of data, *args)``, or None once dropped.

        Through ``monitor.decode`` (an InputCounter): bytes that are not the type
        ('malformed') and an InputError of ``convert`` are dropped and counted there.
        """
        got = self.take_stamped(monitor, data, convert, *args) if isinstance(
            convert, Conversion) else self._take(monitor, data, convert, args)
        return None if got is None else got[1]

    def take_stamped(self, monitor, data, convert, *args):
        """Return ``(header stamp ns, convert(message, *args))``, or None (:meth:`take`)."""
        if isinstance(convert, Conversion):
            return monitor.decode(self._convert, data, convert, args)
        got = self._take(monitor, data, convert, args)
        return None if got is None else (stamp_to_ns(got[0].header.stamp), got[1])

    def _take(self, monitor, data, convert, args):
        msg = monitor.decode(self, data)
        value = None if msg is None else monitor.decode(convert, msg, *args)
        return None if value is None else (msg, value)

    def _convert(self, data, convert, args):
        """Return ``(stamp ns, value)`` of ``data`` by ``convert``; InputError if refused."""
        for layout in self._layouts.get(len(data), ()):
            if layout.convert is not convert or layout.args != args:
                continue
            values = layout.unpack(data)
            if layout.constants(values) == layout.expected:
                at = layout.stamp
                ns = _stamp_ns(values[at], values[at + 1], convert.what)
                value = convert.values(ns, layout.values(values), layout.constant, *args)
                self.read_fast += 1
                return ns, value
        msg = self(data)
        ns, value, fields, constant = convert.convert(msg, args)
        self._learn(data, msg, convert, args, fields, constant)
        return ns, value

    def _learn(self, data, msg, convert, args, fields, constant):
        layouts = self._layouts.setdefault(len(data), [])
        if self._encode is None or len(layouts) >= self.LEARN or not hasattr(msg, '__msgtype__'):
            return  # no rosbags (or rclpy decoded it), or as many layouts as kept
        try:
            layouts.append(_Layout(data, msg, self._encode, convert, args, fields, constant))
        except Exception:  # noqa: B902 - a marker not found, rosbags' writer refused: none
            layouts.append(_NO_LAYOUT)

    def __call__(self, data):
        """Return the message ``data`` holds."""
        if self._decode is not None:
            try:
                return self._decode(data)
            except Exception:  # noqa: B902 - rclpy's decoder has the last word
                pass
        from rclpy.serialization import deserialize_message
        try:
            return deserialize_message(data, self.msg_type)
        except Exception as exc:  # noqa: B902 - whatever the bytes make it raise: bad input
            raise InputError('malformed', f'not a {self.type_name} '
                                          f'({type(exc).__name__}: {exc})') from None


# --- publishing serialized ---------------------------------------------------------------

def _assign(msg, paths, values):
    """Write ``values`` into the fields of ``msg`` at ``paths`` (from :func:`_field_path`)."""
    for (steps, name), value in zip(paths, values):
        if isinstance(name, int):  # an entry of an array field
            _resolve(msg, steps)[name] = value
        else:
            setattr(_resolve(msg, steps), name, value)


class SerializedOutput:
    """
    The CDR bytes of a per-step message, made by writing its changing fields into fixed bytes.

    ``template`` holds what does not change (frame ids, joint names, unused zeros, the
    length of an array); ``stamp`` is the path of its builtin_interfaces/Time (None: it has
    none), ``fields`` the paths of its float64 fields that change (``'pose.pose.position.x'``,
    ``'points[0].transforms[0].rotation.w'``, ``'data[3]'``), and ``values(*args)`` their
    values, a sequence in that order.  At construction rclpy serializes the template, and
    each field's place is found by serializing it once with a marker value of its own in
    every field; fields next to each other in the bytes are written in one go.  Then it is
    checked: the bytes made here for test values must decode (rclpy) to the message holding
    them.  (They are rclpy's bytes of that message but for the alignment padding, which
    rclpy's serializer does not initialise: it holds whatever its buffer held.)
    Publishing bytes skips rclpy's conversion of a Python message (docs/performance.md).  If a
    place is not found or the check fails, a call fills the template and returns it as a
    message instead: the same message, by rclpy's slower path (``serialized`` says which).

    Parameters
    ----------
    template : rclpy message
        Owned by this object from now on (the slower path fills it again each call).
    stamp : str or None
    fields : sequence of str
    values : callable
        ``values(*args)`` -> a float per field.

    """

    def __init__(self, template, stamp, fields, values):
        self.template = template
        self.values = values
        self._stamp = None  # the steps to the stamp
        if stamp is not None:
            self._stamp = field_steps(stamp)
        self._paths = [_field_path(f) for f in fields]
        try:
            self._locate()
        except _NotLocated:
            self._buffer = None

    @property
    def serialized(self):
        """Return True if calls return bytes (False: the rclpy message, filled)."""
        return self._buffer is not None

    def _fill(self, stamp_ns, values):
        if self._stamp is not None:
            set_stamp(_resolve(self.template, self._stamp), stamp_ns)
        _assign(self.template, self._paths, values)
        return self.template

    def _locate(self):
        from rclpy.serialization import deserialize_message, serialize_message
        n = len(self._paths)
        base = serialize_message(self._fill(0, [0.0] * n))
        order = '<' if base[1] == 1 else '>'  # encapsulation: CDR little or big endian
        time_s, double = struct.Struct(order + 'iI'), struct.Struct(order + 'd')
        # One serialization with a marker in every field, each its own value; a marker
        # found other than once, and the place is not known.
        marks = [_marker(i) for i in range(n)]
        data = serialize_message(self._fill(time_ns(_MARK_SEC, _MARK_NANOSEC), marks))
        self._stamp_at = (None if self._stamp is None
                          else _place(data, time_s.pack(_MARK_SEC, _MARK_NANOSEC)))
        runs = []  # [offset, first field, end]: fields back to back in the bytes
        for i, mark in enumerate(marks):
            at = _place(data, double.pack(mark))
            if runs and at == runs[-1][0] + 8 * (i - runs[-1][1]):
                runs[-1][2] = i + 1
            else:
                runs.append([at, i, i + 1])
        self._buffer, self._time = bytearray(base), time_s
        self._runs = [(struct.Struct(f'{order}{end - first}d'), at, first, end)
                      for at, first, end in runs]
        test = [0.1 + 1.25 * i for i in range(n)]
        made = deserialize_message(self._pack(1_234_567_890_123, test), type(self.template))
        if made != self._fill(1_234_567_890_123, test):
            raise _NotLocated

    def _pack(self, stamp_ns, values):
        buffer = self._buffer
        if self._stamp_at is not None:
            self._time.pack_into(buffer, self._stamp_at, *divmod(stamp_ns, 1_000_000_000))
        for packer, at, first, end in self._runs:
            packer.pack_into(buffer, at, *values[first:end])
        return bytes(buffer)

    def __call__(self, stamp_ns, *args):
        """Return the message stamped ``stamp_ns`` (int ns; None without a stamp)."""
        values = self.values(*args)
        if self._buffer is None:
            return self._fill(stamp_ns, values)
        return self._pack(stamp_ns, values)


# --- time --------------------------------------------------------------------------------

def ns_to_stamp(ns):
    """Return integer nanoseconds as builtin_interfaces/Time."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def check_stamp(stamp, what):
    """
    Return builtin_interfaces/Time ``stamp`` as integer ns if it is a valid stamp.

    Raises InputError('stamp_invalid') for a negative ``sec`` (before the epoch, or before
    the simulator's t = 0) or a ``nanosec`` of a second or more (not normalised).
    """
    return _stamp_ns(stamp.sec, stamp.nanosec, what)


def _stamp_ns(sec, nanosec, what):
    """:func:`check_stamp` of a stamp's two fields."""
    if sec < 0 or nanosec >= 1_000_000_000:
        raise InputError('stamp_invalid', f'{what} stamp is sec {sec}, nanosec {nanosec}')
    return time_ns(sec, nanosec)


def set_stamp(stamp, ns):
    """Write integer nanoseconds into an existing builtin_interfaces/Time."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


# --- frames ------------------------------------------------------------------------------

class Frames:
    """Wire convention and frame ids of a node (from its validated parameters)."""

    def __init__(self, params):
        self.convention = params['frame_convention']
        world, body = kin.frame_ids(self.convention)
        self.world = params['world_frame_id'] or world
        self.body = params['body_frame_id'] or body

    def check(self, what, got, want):
        """Raise InputError('frame') if frame id ``got`` is not ``want``."""
        if got != want:
            raise InputError('frame', f'{what} is {got!r}, expected {want!r}')


def _finite(values, what):
    for v in values:
        if not math.isfinite(v):
            raise InputError('non_finite', f'{what} holds {v}')


def _yaw(q, what):
    return _yaw_of(q.x, q.y, q.z, q.w, what)


def _yaw_of(x, y, z, w, what):
    """Return the yaw of a unit quaternion; InputError 'non_finite' or 'quaternion'."""
    _finite((x, y, z, w), what)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InputError('quaternion', f'{what} has norm {norm:.6g}, not 1')
    return kin.yaw_from_quaternion(x, y, z, w)


def _set_quaternion(q, yaw):
    q.x, q.y, q.z, q.w = kin.quaternion_from_yaw(yaw)


# --- odometry ----------------------------------------------------------------------------

#: The fields of nav_msgs/Odometry a model state sets (:func:`odometry_values` fills them).
ODOMETRY_FIELDS = ('pose.pose.position.x', 'pose.pose.position.y',
                   'pose.pose.orientation.x', 'pose.pose.orientation.y',
                   'pose.pose.orientation.z', 'pose.pose.orientation.w',
                   'twist.twist.linear.x', 'twist.twist.linear.y', 'twist.twist.angular.z')
_ODOMETRY_PATHS = [_field_path(f) for f in ODOMETRY_FIELDS]


def odometry_values(eta, nu, convention):
    """Return ODOMETRY_FIELDS' values (floats) of a model state (NED pose, FRD velocity)."""
    pose = kin.pose_to_wire(eta, convention)
    twist = kin.body_to_wire(nu, convention)
    return (float(pose[0]), float(pose[1]), *kin.quaternion_from_yaw(float(pose[2])),
            float(twist[0]), float(twist[1]), float(twist[2]))


def odometry_output(frames):
    """Return a SerializedOutput of :func:`odometry_msg` (no covariances): ``out(t, eta, nu)``."""
    return SerializedOutput(odometry_msg(np.zeros(3), np.zeros(3), 0, frames), 'header.stamp',
                            ODOMETRY_FIELDS, functools.partial(_values_in, odometry_values,
                                                               frames.convention))


def _values_in(values, convention, *args):
    return values(*args, convention)


def odometry_msg(eta, nu, stamp_ns, frames, out=None, covariances=None):
    """
    Pack a model state (NED pose, FRD velocity) as nav_msgs/Odometry on the wire.

    The pose is in ``frames.world``, the twist in ``frames.body`` (child frame), as
    nav_msgs/Odometry defines.  ``out``, if given, is filled and returned instead of a
    new message (publishing copies it, so a node can reuse one).  ``covariances``: the
    3x3 covariances of ``eta`` and ``nu`` (model frames), put on the x, y, yaw entries of
    the 6x6 ones (the others unmeasured).
    """
    msg = Odometry() if out is None else out
    set_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frames.world
    msg.child_frame_id = frames.body
    _assign(msg, _ODOMETRY_PATHS, odometry_values(eta, nu, frames.convention))
    if covariances is not None:
        conv = frames.convention
        msg.pose.covariance = _six(covariance_to_wire(covariances[0], kin.rate_to_wire, conv))
        msg.twist.covariance = _six(covariance_to_wire(covariances[1], kin.body_to_wire,
                                                       conv))
    return msg


def _six(p3):
    """Place a 3x3 (x, y, yaw) covariance into a row-major 6x6 (x y z roll pitch yaw)."""
    cov = [0.0] * 36
    idx = (0, 1, 5)
    for i in range(3):
        for j in range(3):
            cov[6 * idx[i] + idx[j]] = float(p3[i][j])
    for i in (2, 3, 4):
        cov[7 * i] = UNMEASURED_VARIANCE
    return cov


#: The fields of nav_msgs/Odometry a model state is read from (all checked finite).
ODOMETRY_STATE_FIELDS = ('pose.pose.position.x', 'pose.pose.position.y',
                         'pose.pose.position.z', 'pose.pose.orientation.x',
                         'pose.pose.orientation.y', 'pose.pose.orientation.z',
                         'pose.pose.orientation.w', 'twist.twist.linear.x',
                         'twist.twist.linear.y', 'twist.twist.linear.z',
                         'twist.twist.angular.x', 'twist.twist.angular.y',
                         'twist.twist.angular.z')


def _odometry_structure(msg, frames):
    frames.check('odometry header.frame_id', msg.header.frame_id, frames.world)
    frames.check('odometry child_frame_id', msg.child_frame_id, frames.body)
    return ODOMETRY_STATE_FIELDS, None


def _odometry_state(stamp_ns, v, constant, frames):
    _finite(v[0:3], 'odometry position')
    _finite(v[7:13], 'odometry twist')
    yaw = _yaw_of(*v[3:7], 'odometry orientation')
    eta = kin.pose_from_wire((v[0], v[1], yaw), frames.convention)
    nu = kin.body_from_wire((v[7], v[8], v[12]), frames.convention)
    return eta, nu


#: ``state_from_odometry(msg, frames)``: nav_msgs/Odometry as the model's ``(eta, nu)``
#: (NED, FRD).  InputError 'stamp_invalid' (:func:`check_stamp`), 'frame' (wrong frame id),
#: 'non_finite' (NaN or Inf anywhere used), or 'quaternion' (orientation not of unit length).
state_from_odometry = Conversion('odometry', 'header.stamp', _odometry_structure,
                                 _odometry_state)


# --- reference ---------------------------------------------------------------------------

def _point_fields(i, z=False):
    """
    Return the fields of point ``i`` of a reference that eta_d and its rates set.

    ``z``: with the translation's z after its y (what a reference is read from: it is
    checked finite).
    """
    pose = ('translation.x', 'translation.y') + (('translation.z',) if z else ()) + (
        'rotation.x', 'rotation.y', 'rotation.z', 'rotation.w')
    return ([f'points[{i}].transforms[0].{f}' for f in pose]
            + [f'points[{i}].{kind}[0].{f}' for kind in ('velocities', 'accelerations')
               for f in ('linear.x', 'linear.y', 'angular.z')])


#: The fields of a one-point reference (MultiDOFJointTrajectory) eta_d and its rates set.
REFERENCE_FIELDS = tuple(_point_fields(0))


@functools.lru_cache(maxsize=None)
def _reference_fields(n):
    return tuple(f for i in range(n) for f in _point_fields(i))


@functools.lru_cache(maxsize=None)
def _reference_paths(n):
    return [_field_path(f) for f in _reference_fields(n)]


def reference_msg(reference, stamp_ns, frames, joint='vessel', out=None):
    """
    Pack ``(eta_d, eta_d_dot, eta_d_ddot)`` (NED) as a one-point MultiDOFJointTrajectory.

    The point's transform is the desired pose in ``frames.world``; its velocity and
    acceleration are the world-frame first and second time derivatives (``linear.x/y``
    and ``angular.z``), analytic; ``time_from_start`` is zero: the point holds at the
    header stamp.  ``out``: a message made by this function before, to fill again.
    """
    return references_msg([reference], stamp_ns, (0,), frames, joint, out)


def references_msg(references, stamp_ns, offsets_ns, frames, joint='vessel', out=None):
    """
    Pack references as a MultiDOFJointTrajectory, a point each (see :func:`reference_msg`).

    Point ``i`` holds at ``stamp_ns + offsets_ns[i]``: the header stamp is ``stamp_ns``,
    the point's ``time_from_start`` its offset (ns, increasing from 0).  ``out``: a message
    made by this function before, with the same offsets, to fill again.
    """
    if out is None:
        out = MultiDOFJointTrajectory()
        out.header.frame_id = frames.world
        out.joint_names = [joint]
        points = []
        for offset in offsets_ns:
            point = MultiDOFJointTrajectoryPoint()
            point.transforms = [Transform()]
            point.velocities = [Twist()]
            point.accelerations = [Twist()]
            set_stamp(point.time_from_start, offset)
            points.append(point)
        out.points = points
    set_stamp(out.header.stamp, stamp_ns)
    _assign(out, _reference_paths(len(references)),
            _references_values(references, frames.convention))
    return out


def reference_values(reference, convention):
    """Return REFERENCE_FIELDS' values (floats) of ``(eta_d, eta_d_dot, eta_d_ddot)``."""
    eta_d, d1, d2 = reference
    pose = kin.pose_to_wire(eta_d, convention)
    r1, r2 = kin.rate_to_wire(d1, convention), kin.rate_to_wire(d2, convention)
    return (float(pose[0]), float(pose[1]), *kin.quaternion_from_yaw(float(pose[2])),
            float(r1[0]), float(r1[1]), float(r1[2]), float(r2[0]), float(r2[1]), float(r2[2]))


def _references_values(references, convention):
    return [v for reference in references for v in reference_values(reference, convention)]


def reference_output(frames, offsets_ns=(0,), joint='vessel'):
    """
    Return a SerializedOutput of :func:`references_msg`: ``out(stamp, references)``.

    ``references`` is a list of ``(eta_d, eta_d_dot, eta_d_ddot)``, one per offset.
    """
    zero = (np.zeros(3),) * 3
    n = len(offsets_ns)
    return SerializedOutput(references_msg([zero] * n, 0, offsets_ns, frames, joint),
                            'header.stamp', _reference_fields(n),
                            functools.partial(_values_in, _references_values,
                                              frames.convention))


@functools.lru_cache(maxsize=None)
def _reference_state_fields(n):
    return tuple(f for i in range(n) for f in _point_fields(i, z=True))


def _reference_structure(msg, frames):
    frames.check('reference header.frame_id', msg.header.frame_id, frames.world)
    if not len(msg.points):
        raise InputError('shape', 'reference has no point')
    offsets, last = [], -1
    for i, point in enumerate(msg.points):
        if (len(point.transforms) != 1 or len(point.velocities) != 1
                or len(point.accelerations) != 1):
            raise InputError('shape', f'reference point {i} must have one transform, '
                                      'velocity and acceleration')
        offset = check_stamp(point.time_from_start, f'reference point {i} time_from_start')
        if offset <= last:
            raise InputError('shape', f'reference point {i}: time_from_start {offset} ns '
                                      f'not after the last point\'s {last} ns')
        offsets.append(offset)
        last = offset
    return _reference_state_fields(len(offsets)), offsets


def _reference_states(stamp_ns, v, offsets, frames):
    out, convention = [], frames.convention
    for i, offset in enumerate(offsets):
        p = v[13 * i:13 * i + 13]
        _finite(p[0:3], 'reference translation')
        yaw = _yaw_of(*p[3:7], 'reference rotation')
        _finite(p[7:10], 'reference velocity')
        _finite(p[10:13], 'reference acceleration')
        out.append((stamp_ns + offset, (kin.pose_from_wire((p[0], p[1], yaw), convention),
                                        kin.rate_from_wire(p[7:10], convention),
                                        kin.rate_from_wire(p[10:13], convention))))
    return out


#: ``reference_points(msg, frames)``: a MultiDOFJointTrajectory as
#: ``[(stamp_ns, (eta_d, eta_d_dot, eta_d_ddot))]``, a reference per point, stamped with the
#: header stamp plus its ``time_from_start``.  InputError 'stamp_invalid' (the header's or a
#: ``time_from_start``), 'frame', 'non_finite', 'quaternion', or 'shape' (no point, a point
#: without exactly one transform, velocity and acceleration, or ``time_from_start`` not
#: increasing).
reference_points = Conversion('reference', 'header.stamp', _reference_structure,
                              _reference_states)


def reference_from_msg(msg, frames):
    """
    Unpack a one-point reference into ``(eta_d, eta_d_dot, eta_d_ddot)``.

    See :func:`reference_points`.

    Raises InputError('shape') if it has more than one point.
    """
    points = reference_points(msg, frames)
    if len(points) != 1:
        raise InputError('shape', f'reference has {len(points)} points, expected one')
    return points[0][1]


# --- wrench ------------------------------------------------------------------------------

#: The fields of geometry_msgs/WrenchStamped a 3-DOF wrench sets.
WRENCH_FIELDS = ('wrench.force.x', 'wrench.force.y', 'wrench.torque.z')
_WRENCH_PATHS = [_field_path(f) for f in WRENCH_FIELDS]


def wrench_values(tau, convention):
    """Return WRENCH_FIELDS' values (floats) of a body-frame (FRD) wrench."""
    w = kin.body_to_wire(tau, convention)
    return float(w[0]), float(w[1]), float(w[2])


def wrench_msg(tau, stamp_ns, frame_id, convention, out=None):
    """Pack a body-frame (FRD) wrench as geometry_msgs/WrenchStamped (``out``: to refill)."""
    msg = WrenchStamped() if out is None else out
    set_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frame_id
    _assign(msg, _WRENCH_PATHS, wrench_values(tau, convention))
    return msg


def vector_output(frame_id):
    """Return a SerializedOutput of geometry_msgs/Vector3Stamped: ``out(stamp, xyz)``."""
    template = Vector3Stamped()
    template.header.frame_id = frame_id
    return SerializedOutput(template, 'header.stamp', ('vector.x', 'vector.y', 'vector.z'),
                            _floats)


def array_output(dims):
    """
    Return a SerializedOutput of std_msgs/Float64MultiArray: ``out(None, values)``.

    ``dims``: the layout, ``(label, size, stride)`` per dimension; the array has the first
    one's stride of entries (the layout's convention), ``values`` as many numbers.
    """
    template = Float64MultiArray()
    template.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                           for label, size, stride in dims]
    n = dims[0][2]
    template.data = [0.0] * n
    return SerializedOutput(template, None, [f'data[{i}]' for i in range(n)], _floats)


def _floats(values):
    """Return numbers (a numpy array, or any sequence) as a list of Python floats."""
    if isinstance(values, np.ndarray):
        return values.astype(float, copy=False).ravel().tolist()
    return [float(v) for v in values]


def clock_output():
    """Return a SerializedOutput of rosgraph_msgs/Clock: ``out(stamp)``."""
    return SerializedOutput(ClockMsg(), 'clock', (), tuple)


def wrench_output(frame_id, convention):
    """Return a SerializedOutput of :func:`wrench_msg`: ``out(stamp, tau)``."""
    return SerializedOutput(wrench_msg(np.zeros(3), 0, frame_id, convention), 'header.stamp',
                            WRENCH_FIELDS, functools.partial(_values_in, wrench_values,
                                                             convention))


#: The fields of geometry_msgs/WrenchStamped a tau is read from (all checked finite).
WRENCH_STATE_FIELDS = ('wrench.force.x', 'wrench.force.y', 'wrench.force.z',
                       'wrench.torque.x', 'wrench.torque.y', 'wrench.torque.z')


def _wrench_structure(msg, frames):
    frames.check('wrench header.frame_id', msg.header.frame_id, frames.body)
    return WRENCH_STATE_FIELDS, None


def _wrench_tau(stamp_ns, v, constant, frames):
    _finite(v, 'wrench')
    return kin.body_from_wire((v[0], v[1], v[5]), frames.convention)


#: ``tau_from_wrench(msg, frames)``: geometry_msgs/WrenchStamped as a body-frame (FRD) tau.
#: InputError 'stamp_invalid', 'frame' or 'non_finite'.
tau_from_wrench = Conversion('wrench', 'header.stamp', _wrench_structure, _wrench_tau)


def _no_fields(msg):
    return (), None


#: ``clock_stamp(msg)``: a rosgraph_msgs/Clock's stamp (ns); InputError 'stamp_invalid'.
clock_stamp = Conversion('/clock', 'clock', _no_fields, lambda stamp_ns, v, c: stamp_ns)


# --- sensors and environment --------------------------------------------------------------

#: Variance put on what a sensor message does not measure (REP-145 style: "unknown").
UNMEASURED_VARIANCE = 1e9


def _planar_covariance(var_x, var_y):
    """Return a 6x6 row-major covariance: the two planar variances, the rest unmeasured."""
    cov = [0.0] * 36
    cov[0], cov[7] = float(var_x), float(var_y)
    for i in (14, 21, 28, 35):
        cov[i] = UNMEASURED_VARIANCE
    return cov


def _yaw_covariance(var):
    """Return a 3x3 row-major covariance with only the z axis measured."""
    return [UNMEASURED_VARIANCE, 0.0, 0.0, 0.0, UNMEASURED_VARIANCE, 0.0, 0.0, 0.0, float(var)]


def _stamped(msg_type, stamp_ns, frame_id):
    """Return a new message of ``msg_type`` with its header stamped and framed."""
    msg = msg_type()
    set_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frame_id
    return msg


def gnss_msg(m, stamp_ns, frames):
    """Pack a GNSS Measurement as geometry_msgs/PoseWithCovarianceStamped (world frame)."""
    msg = _stamped(PoseWithCovarianceStamped, stamp_ns, frames.world)
    pose = kin.pose_to_wire((m.value[0], m.value[1], 0.0), frames.convention)
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.pose.orientation.w = 1.0
    var_n, var_e = m.variance
    # ENU's x is east, NED's x is north: the variances swap with the axes.
    msg.pose.covariance = (_planar_covariance(var_e, var_n) if frames.convention == 'enu'
                           else _planar_covariance(var_n, var_e))
    return msg


def imu_msg(m, stamp_ns, frames):
    """Pack a compass (and gyro) Measurement as sensor_msgs/Imu (heading in the world frame)."""
    msg = _stamped(Imu, stamp_ns, frames.body)
    yaw = kin.pose_to_wire((0.0, 0.0, m.value[0]), frames.convention)[2]
    _set_quaternion(msg.orientation, float(yaw))
    msg.orientation_covariance = _yaw_covariance(m.variance[0])
    if m.rate is None:
        msg.angular_velocity_covariance = [-1.0] + [0.0] * 8  # not provided (sensor_msgs)
    else:
        msg.angular_velocity.z = float(kin.body_to_wire((0.0, 0.0, m.rate),
                                                        frames.convention)[2])
        msg.angular_velocity_covariance = _yaw_covariance(m.rate_variance)
    msg.linear_acceleration_covariance = [-1.0] + [0.0] * 8
    return msg


def velocity_msg(m, stamp_ns, frames):
    """Pack a body-velocity Measurement as geometry_msgs/TwistWithCovarianceStamped."""
    msg = _stamped(TwistWithCovarianceStamped, stamp_ns, frames.body)
    w = kin.body_to_wire((m.value[0], m.value[1], 0.0), frames.convention)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(w[0]), float(w[1])
    msg.twist.covariance = _planar_covariance(*m.variance)  # FLU and FRD share x and y axes
    return msg


def wave_elevation_msg(zeta, stamp_ns, frames):
    """
    Pack a wave elevation ``zeta`` (m, up) as geometry_msgs/PointStamped in the world frame.

    ``point.z`` is the elevation in either frame convention; x and y are 0 (at the vessel).
    The simulator's (environment/wave_elevation) and the wave gauge's (sensors/wave_elevation).
    """
    return vector_msg((0.0, 0.0, zeta), stamp_ns, frames.world, PointStamped)


#: The largest wave elevation taken (m): beyond any sea (a 30 m Hs has crests of about 60 m).
MAX_WAVE_ELEVATION = 100.0


def wave_elevation_from_msg(msg, frames):
    """
    Unpack a wave elevation (PointStamped, ``point.z``, m, up) into ``(zeta,)``.

    Raises InputError 'frame', 'non_finite' or 'range' (beyond MAX_WAVE_ELEVATION).
    """
    check_stamp(msg.header.stamp, 'wave elevation')
    frames.check('wave elevation header.frame_id', msg.header.frame_id, frames.world)
    z = msg.point.z
    _finite((z,), 'wave elevation')
    if abs(z) > MAX_WAVE_ELEVATION:
        raise InputError('range', f'wave elevation {z} m is beyond +-{MAX_WAVE_ELEVATION} m')
    return (float(z),)


def wind_msg(m, stamp_ns, frames):
    """
    Pack an apparent-wind Measurement as geometry_msgs/Vector3Stamped in the body frame.

    ``vector`` is the air's velocity relative to the hull (m/s; x, y in the body frame's
    convention, z 0), what an anemometer reports.
    """
    w = kin.body_to_wire((m.value[0], m.value[1], 0.0), frames.convention)
    return vector_msg((w[0], w[1], 0.0), stamp_ns, frames.body, Vector3Stamped)


#: The largest apparent wind taken (m/s): beyond any wind a vessel keeps station in.
MAX_APPARENT_WIND = 100.0


def wind_from_msg(msg, frames):
    """
    Unpack an apparent wind (Vector3Stamped, body frame) into ``((x, y) m/s FRD,)``.

    Raises InputError 'frame', 'non_finite' or 'range' (a speed beyond MAX_APPARENT_WIND).
    """
    check_stamp(msg.header.stamp, 'apparent wind')
    frames.check('apparent wind header.frame_id', msg.header.frame_id, frames.body)
    v = msg.vector
    _finite((v.x, v.y, v.z), 'apparent wind')  # z is not used: a non-finite one is corrupt
    if math.hypot(v.x, v.y) > MAX_APPARENT_WIND:
        raise InputError('range', f'apparent wind {math.hypot(v.x, v.y):.6g} m/s is beyond '
                                  f'{MAX_APPARENT_WIND} m/s')
    w = kin.body_from_wire((v.x, v.y, 0.0), frames.convention)
    return ((float(w[0]), float(w[1])),)


def _planar_block(cov, what):
    """
    Return the x-y block of a row-major 6x6 covariance, checked positive definite.

    Raises InputError('covariance') unless it is symmetric and positive definite.
    """
    a = np.array([[cov[0], cov[1]], [cov[6], cov[7]]], float)
    _finite(a.ravel(), what)
    # np.allclose(a, a.T, rtol=1e-9, atol=0) on floats: finite off-diagonals of opposite
    # sign near the float limit overflow their difference to inf, which Python's floats do
    # without numpy's RuntimeWarning (an exception under -W error, not the InputError).
    xy, yx = float(a[0, 1]), float(a[1, 0])
    if not (abs(xy - yx) <= 1e-9 * abs(yx) and abs(yx - xy) <= 1e-9 * abs(xy)):
        raise InputError('covariance', f'{what} is not symmetric')
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        raise InputError('covariance', f'{what} is not positive definite: '
                                       f'{a.ravel().tolist()}') from None
    return a


def gnss_from_msg(msg, frames):
    """
    Unpack a GNSS fix (PoseWithCovarianceStamped) into ``(xy NED m, variances m^2)``.

    Raises
    ------
    InputError
        'frame', 'non_finite', or 'covariance' (the x-y block not positive definite).

    """
    check_stamp(msg.header.stamp, 'GNSS')
    frames.check('GNSS header.frame_id', msg.header.frame_id, frames.world)
    p = msg.pose.pose.position
    _finite((p.x, p.y), 'GNSS position')
    block = _planar_block(msg.pose.covariance, 'GNSS x-y covariance')
    ne = kin.pose_from_wire((p.x, p.y, 0.0), frames.convention)
    # ENU's x is east, NED's x is north: the variances swap with the axes.
    var = np.diag(block)[::-1] if frames.convention == 'enu' else np.diag(block)
    return (float(ne[0]), float(ne[1])), (float(var[0]), float(var[1]))


def imu_from_msg(msg, frames):
    """
    Unpack a heading (and yaw rate) from sensor_msgs/Imu into model frames.

    Returns ``(heading rad NED, variance, rate rad/s FRD or None, rate variance or
    None)``.  Raises InputError 'frame', 'non_finite', 'quaternion', 'covariance' (the yaw
    variance not positive; an orientation covariance of -1, "no orientation", included).
    """
    check_stamp(msg.header.stamp, 'IMU')
    frames.check('IMU header.frame_id', msg.header.frame_id, frames.body)
    yaw = _yaw(msg.orientation, 'IMU orientation')
    var = msg.orientation_covariance[8]
    if not (math.isfinite(var) and var > 0.0) or msg.orientation_covariance[0] == -1.0:
        raise InputError('covariance', f'IMU yaw variance {var} is not positive')
    heading = float(kin.pose_from_wire((0.0, 0.0, yaw), frames.convention)[2])
    rate = rate_var = None
    if msg.angular_velocity_covariance[0] != -1.0:
        rate_var = msg.angular_velocity_covariance[8]
        if not (math.isfinite(rate_var) and rate_var > 0.0):
            raise InputError('covariance', f'IMU yaw-rate variance {rate_var} is not positive')
        _finite((msg.angular_velocity.z,), 'IMU angular velocity')
        rate = float(kin.body_from_wire((0.0, 0.0, msg.angular_velocity.z),
                                        frames.convention)[2])
    return heading, float(var), rate, rate_var


def velocity_from_msg(msg, frames):
    """Unpack TwistWithCovarianceStamped into ``([u, v] m/s FRD, variances)``."""
    check_stamp(msg.header.stamp, 'velocity')
    frames.check('velocity header.frame_id', msg.header.frame_id, frames.body)
    t = msg.twist.twist.linear
    _finite((t.x, t.y), 'velocity')
    block = _planar_block(msg.twist.covariance, 'velocity covariance')
    uv = kin.body_from_wire((t.x, t.y, 0.0), frames.convention)
    return (float(uv[0]), float(uv[1])), (float(block[0, 0]), float(block[1, 1]))


def covariance_to_wire(P, convert, convention):
    """
    Return the 3x3 covariance ``P`` of a model-frame vector on the wire: ``T P T^T``.

    ``convert`` is the vector's linear wire map (:func:`kin.rate_to_wire` for a pose's
    increments, :func:`kin.body_to_wire` for a body vector), applied to the columns and
    then to the rows, so the map is written once.
    """
    tp = np.array([convert(col, convention) for col in np.asarray(P, float).T]).T
    return np.array([convert(row, convention) for row in tp])


def sensor_step_msg(node, stamp_ns, counts):
    """Pack the simulator's step (messages published so far per sensor kind)."""
    return diagnostic_array(node, stamp_ns, safety.OK, 'sensor step',
                            [(k, str(int(v))) for k, v in sorted(counts.items())])


def sensor_step_from_msg(msg):
    """Unpack a sensors/step message into ``{kind: count}``; InputError 'shape' if bad."""
    check_stamp(msg.header.stamp, 'sensors/step')
    try:
        return {kv.key: int(kv.value) for kv in msg.status[0].values}
    except (IndexError, ValueError) as exc:
        raise InputError('shape', f'not a sensors/step message ({exc})') from None


def vector_msg(values, stamp_ns, frame_id, out_type):
    """Pack three floats as geometry_msgs/Vector3Stamped or PointStamped."""
    msg = _stamped(out_type, stamp_ns, frame_id)
    target = msg.vector if hasattr(msg, 'vector') else msg.point
    target.x, target.y, target.z = (float(v) for v in values)
    return msg


# --- thrusters -------------------------------------------------------------------------

#: The allocator's command to the thrusters (sensor_msgs/JointState).
THRUSTER_COMMAND_TOPIC = 'thrusters/command'


def _angle_sign(frames):
    """FRD angles turn from the bow to starboard; FLU ('enu') ones to port."""
    return 1.0 if frames.convention == 'ned' else -1.0


def thrusters_msg(names, thrusts, angles, stamp_ns, frames):
    """Pack thrusts (N) and angles (rad, FRD) as sensor_msgs/JointState (angle = position)."""
    msg = _stamped(JointState, stamp_ns, frames.body)
    msg.name = list(names)
    sign = _angle_sign(frames)
    msg.position = [sign * float(a) for a in angles]
    msg.effort = [float(f) for f in thrusts]
    return msg


def thrusters_from_msg(msg, names, frames):
    """
    Unpack a thruster command into ``(thrusts N, angles rad FRD)`` in the layout's order.

    Raises
    ------
    InputError
        'names' (not the layout's thrusters, in order), 'shape' (lists of other lengths),
        'non_finite'.

    """
    check_stamp(msg.header.stamp, 'thruster command')
    if list(msg.name) != list(names):
        raise InputError('names', f'thrusters {list(msg.name)}, expected {list(names)}')
    if len(msg.effort) != len(names) or len(msg.position) != len(names):
        raise InputError('shape', 'effort and position must have one entry per thruster')
    _finite(msg.effort, 'thruster effort')
    _finite(msg.position, 'thruster position')
    sign = _angle_sign(frames)
    return [float(f) for f in msg.effort], [sign * float(a) for a in msg.position]


# --- input bookkeeping -------------------------------------------------------------------

def drop_warner(node):
    """Return ``warn(text)`` for a runtime's InputCounters: a WARN, throttled by its kind."""
    return lambda text: log_event(node, safety.WARN, text)


def clock_error(node):
    """Return ``error(text)`` for a runtime's InputCounters' clock mismatches: an ERROR."""
    return lambda text: log_event(node, safety.ERROR, text)


_LEVELS = {safety.OK: DiagnosticStatus.OK, safety.WARN: DiagnosticStatus.WARN,
           safety.ERROR: DiagnosticStatus.ERROR}


_THROTTLES = weakref.WeakKeyDictionary()  # node -> its LogThrottle


def log_event(node, level, message, throttle=1.0):
    """
    Log a runtime's ``('log', level, message)`` event at its severity.

    A WARN or an ERROR is throttled by its kind (:class:`~marine_dp.runtime.logs.LogThrottle`:
    its repeats within ``throttle`` s are held back and counted), not by rclpy's call site,
    which all of a node's events share.
    """
    logger = node.get_logger()
    if level not in (safety.ERROR, safety.WARN):
        logger.info(message)
        return
    gate = _THROTTLES.get(node)
    if gate is None:
        gate = _THROTTLES[node] = LogThrottle()
    text = gate.admit(level, message, throttle)
    if text is None:
        return
    if level == safety.ERROR:
        logger.error(text)
    else:
        logger.warning(text)


def diagnostic_array(node, stamp_ns, level, message, values):
    """
    Build a DiagnosticArray with one status named after the node.

    ``level`` is one of :mod:`marine_dp.core.safety`'s; ``values`` are ``(key, value)``
    string pairs.
    """
    status = DiagnosticStatus(level=_LEVELS[level], name=f'marine_dp: {node.get_name()}',
                              message=message, hardware_id=node.get_fully_qualified_name())
    status.values = [KeyValue(key=k, value=v) for k, v in values]
    arr = DiagnosticArray()
    arr.header.stamp = ns_to_stamp(stamp_ns)
    arr.status = [status]
    return arr


# --- parameters --------------------------------------------------------------------------

def descriptor(p):
    """Return the ParameterDescriptor of a schema Param."""
    d = ParameterDescriptor(description=p.description, read_only=p.read_only,
                            dynamic_typing=True)
    d.additional_constraints = '; '.join((['required'] if p.required else []) + p.constraints)
    lo = p.low if p.low is not None else (0.0 if p.positive else None)
    if p.kind == 'double' and lo is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(lo), to_value=float(p.high) if p.high is not None else 1e300,
            step=0.0)]
    elif p.kind == 'integer' and lo is not None and p.high is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(p.high), step=1)]
    return d


#: Parameters that rclpy itself gives every node (not the schema's).
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def declare_schema(node, schema):
    """
    Declare every parameter of ``SCHEMAS[schema]`` on ``node``; return them validated.

    With no parameter of the schema given at all (``ros2 run marine_dp dp_controller``
    alone), the values are the installed config/paper.yaml's section for ``schema``, and
    the node's first log line says so.  Otherwise a required parameter that is not
    given, or an override that names no parameter of the node (a typo such as
    ``-p harmonic:=3``), stops the node naming it.

    Raises
    ------
    ConfigError
        If a value given at start (a params file, ``-p``, parameter_overrides) is bad,
        names no parameter, or a required one is missing.

    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    entries = SCHEMAS[schema]
    names = {p.name for p in entries}
    given = rclpy_private.parameter_override_names(node)
    unknown = sorted(n for n in given - names - set(RCLPY_PARAMETERS)
                     if not n.startswith('qos_overrides.'))
    if unknown:
        raise ConfigError(unknown[0], f'not a parameter of {node.get_name()}: '
                                      + unknown_message(unknown[0], names))
    fallback = {}
    if not given & names and any(p.required for p in entries):
        fallback = paper_section(schema)
        node.get_logger().info(f'no parameters given: using {default_config()} (the '
                               "paper's Section 5); pass --params-file for your vessel")
    values = {}
    for p in entries:
        default = fallback.get(p.name, p.default)
        if isinstance(default, list) and p.kind == 'double_array':
            default = [float(v) for v in default]
        try:
            values[p.name] = node.declare_parameter(p.name, default, descriptor(p)).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ConfigError(p.name, f'refused by rclpy ({exc})') from None
    out = validate(schema, values)
    if out.get('time_mode') == 'lockstep' and node.get_parameter('use_sim_time').value:
        # Lockstep runs on the messages' stamps: rclpy's /clock subscription would only
        # cost a callback a step (the installed files set use_sim_time for real time).
        from rclpy.parameter import Parameter
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        node.get_logger().debug('lockstep: on the stamps, use_sim_time off')
    return out


class ParameterGuard:
    """
    Validate run-time parameter changes against the schema and a deeper check.

    ``check(merged_values)`` builds whatever the node would build from the new values
    (gains, a reference, ...) and raises ConfigError if that fails; ``apply(merged,
    built)`` is called after the change is accepted.  An invalid change is refused with
    the reason and leaves the node untouched.
    """

    def __init__(self, node, schema, values, check, apply):
        self.node, self.schema, self.values = node, schema, values
        self._check, self._apply = check, apply
        self._pending = None
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)

    def _on_set(self, params):
        merged = dict(self.values)
        names = {p.name for p in SCHEMAS[self.schema]}
        for param in params:
            if param.name not in names:
                continue  # use_sim_time and the like: rclpy's own
            merged[param.name] = param.value
        try:
            merged = validate(self.schema, merged)
            built = self._check(merged)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (merged, built)
        return SetParametersResult(successful=True)

    def _on_post_set(self, params):
        if self._pending is None:
            return
        merged, built = self._pending
        self._pending = None
        self.values.clear()
        self.values.update(merged)
        self._apply(merged, built)


class Finished:
    """A node's "my work is done": ``run_node`` then ends the process with code 0."""

    def __init__(self):
        self._set = False
        self._callbacks = []

    def set(self):
        """Mark the node's work as done (and tell whoever asked with :meth:`on_set`)."""
        self._set = True
        for callback in self._callbacks:
            callback()

    def on_set(self, callback):
        """Call ``callback()`` when :meth:`set` is (``run_nodes`` stops spinning then)."""
        self._callbacks.append(callback)

    def is_set(self):
        """Return True once set."""
        return self._set


def exit_on_simulation_done(node):
    """Subscribe ``node`` to ``simulation_done`` if its ``exit_on_simulation_done`` is on."""
    if not node.params['exit_on_simulation_done']:
        return

    def on_done(_msg):
        node.get_logger().info('the simulator says its run is done: exiting')
        node.finished.set()
    node.create_subscription(Empty, SIMULATION_DONE_TOPIC, on_done, LATCHED_QOS)


def _ignore_signals():
    """Ignore SIGINT and SIGTERM from here on: a second signal must not cut the cleanup."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # not the main thread
            pass


def run_nodes(name, build, args=None, spin=None, make_executor=None, start_errors=(),
              stop_errors=(), close=None):
    """
    Run nodes the Jazzy way; return the process exit code.

    ``build()`` makes the nodes (after ``rclpy.init(args=args)``); ``spin(executor,
    nodes)`` runs them (default: until every node's ``finished`` is set, if any has one,
    or the context goes down); ``make_executor()`` gives the executor (default: the one
    the first node's ``executor`` parameter names, else a SingleThreadedExecutor; the
    recorder's message-info callbacks need the latter).  A bad parameter at start
    (ConfigError, or one of ``start_errors``) stops with the reason and exit code 2; one of
    ``stop_errors`` raised while spinning stops with the reason and exit code 1.
    ``close(node)`` runs for each node before it is destroyed, whatever ended the run (the
    recorder closes its bag there); nodes that end by themselves first wait for their
    reliable subscribers' acknowledgments (at most ``ACK_WAIT_S``).  SIGINT and SIGTERM at
    any moment end with code 0: rclpy's handlers shut the context down, and whatever that
    interrupts (a wait, a publish inside a callback) ends the spin quietly; once the
    context is down, no error of rclpy's is the nodes'.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.task import Future
    import faulthandler
    # SIGUSR1 prints every thread's stack to stderr: what a process that does not end is
    # doing (a test sends it before giving up on one).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy_private.tolerate_half_built_executors()
    context = None
    nodes = []
    code = 0
    try:
        rclpy.init(args=args)
        signal_state.RCLPY_RUNNING = True
        context = rclpy.get_default_context()
        if signal_state.SIGNALLED is not None:  # a signal before rclpy's handlers
            return 0
        try:
            nodes = list(build())
            _set_priority(nodes)
        except (ConfigError, *start_errors) as exc:
            print(f'[{name}] refusing to start: {exc}', flush=True)
            return 2
        if make_executor:
            executor = make_executor()
        elif nodes and getattr(nodes[0], 'params', {}).get('executor') == 'events':
            from rclpy.experimental import EventsExecutor  # the node's 'executor' parameter
            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        if spin is not None:
            spin(executor, nodes)
        else:
            flags = [f for f in (getattr(n, 'finished', None) for n in nodes) if f is not None]
            all_done = Future()

            def check():
                if flags and all(f.is_set() for f in flags) and not all_done.done():
                    all_done.set_result(True)
            for f in flags:
                f.on_set(check)
            check()
            while context.ok() and not all_done.done():
                # Callback after callback without a return to Python in between (the
                # EventsExecutor), in bounded waits: it does not wake when SIGINT shuts
                # the context down.
                executor.spin_until_future_complete(all_done, timeout_sec=0.2)
            if context.ok():
                _wait_for_acks(nodes, ACK_WAIT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except stop_errors as exc:
        print(f'[{name}] stopped: {exc}', flush=True)
        code = 1
    except Exception:  # noqa: B902 - only while shutting down, see the docstring
        if context is None or context.ok():
            raise
    finally:
        _ignore_signals()
        signal_state.RCLPY_RUNNING = False
        for node in nodes:
            if close is not None:
                try:
                    close(node)
                except stop_errors as exc:
                    print(f'[{name}] could not close: {exc}', flush=True)
                    code = 1
            try:
                node.destroy_node()
            except Exception:  # noqa: B902 - a node half torn down by the shutdown
                if context is not None and context.ok():
                    raise
        rclpy.try_shutdown()
    return code


def _set_priority(nodes):
    """
    Apply ``realtime_priority`` to the whole process (0: nothing).

    Several nodes in one process (dp_demo): the highest any of them asks for, since the
    process has one scheduling.
    """
    from marine_dp.runtime.process import set_realtime_priority
    asked = [(getattr(n, 'params', None) or {}).get('realtime_priority', 0) for n in nodes]
    priority = max(asked, default=0)
    threads = set_realtime_priority(priority)
    if threads:
        nodes[asked.index(priority)].get_logger().info(
            f'realtime_priority {priority}: SCHED_FIFO on every thread of the process '
            f'({threads} now)')


#: How long a node that ends by itself waits for its reliable subscribers' acknowledgments.
ACK_WAIT_S = 2.0


def _wait_for_acks(nodes, seconds):
    """
    Wait (at most ``seconds`` in all) until every publisher's messages are acknowledged.

    A node that ends by itself (its run is done) would otherwise take with it what its
    reliable writers had not yet got through to every reader: on a lossy link the last
    messages to the recorder, still being repaired.
    """
    from rclpy.duration import Duration
    end = time.monotonic() + seconds
    for node in nodes:
        for pub in node.publishers:
            left = end - time.monotonic()
            if left <= 0.0:
                return
            try:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Exception:  # noqa: B902 - a best-effort writer, or the context going down
                pass


def run_node(node_class, args=None, **kwargs):
    """Run one node of ``node_class`` with :func:`run_nodes`; return the exit code."""
    return run_nodes(node_class.NAME, lambda: [node_class()], args, **kwargs)
