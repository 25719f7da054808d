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
Which recorded messages make one lockstep step: decided by header stamps (ROS-free).

A bag's log time is when the recorder received a message, on its own clock; across
processes it does not follow the header stamps (a reference stamped 170 ms can be logged
after the odometry stamped 171 ms), and ``ros2 bag record`` logs the same way.  A lockstep
step is therefore defined by the stamps: step k is the trigger message (``odom``) of the
k-th distinct stamp t_k, preceded by every not yet played stamped message of the other
topics with a stamp up to t_k (the ``reference`` of t_k among them), each (topic, stamp)
once; messages without a header (``/clock``, arrays) go in log-time order before the first
trigger logged after them.  The player publishes a step, then waits for the answer stamped
t_k.  The trigger's repeats of one stamp (a lockstep resend) are played once.
"""

import struct


def stamp_to_ns(stamp):
    """Return a builtin_interfaces/Time (anything with ``sec``, ``nanosec``) as integer ns."""
    return time_ns(stamp.sec, stamp.nanosec)


def point_stamps_ns(msg):
    """
    Return the stamp of each point of a trajectory message (decoded), as integer ns.

    A point holds at the header stamp plus its ``time_from_start``.
    """
    start = stamp_to_ns(msg.header.stamp)
    return [start + stamp_to_ns(point.time_from_start) for point in msg.points]


def time_ns(sec, nanosec):
    """Return a stamp's ``sec`` and ``nanosec`` as integer ns."""
    return sec * 1_000_000_000 + nanosec


def header_stamp_ns(data):
    """
    Return the header stamp (ns) of a serialised (CDR) message whose first field is a Header.

    ``std_msgs/Header`` starts with ``builtin_interfaces/Time stamp`` (int32 sec, uint32
    nanosec), right after the 4-byte CDR encapsulation header.
    """
    if len(data) < 12:
        raise ValueError(f'a CDR message of {len(data)} bytes has no header stamp')
    order = '<' if data[1] == 1 else '>'  # encapsulation 0x0001: little endian
    return time_ns(*struct.unpack_from(order + 'iI', data, 4))


def starts_with_header(schema_text):
    """Return True if a ``ros2msg`` schema's first field is a ``std_msgs/Header``."""
    for line in schema_text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        if line.startswith('====='):
            return False
        return line.split()[0] in ('std_msgs/Header', 'Header', 'std_msgs/msg/Header')
    return False


class Step:
    """
    One lockstep step: publish ``before``, then ``trigger``, then wait for ``stamp_ns``.

    Attributes
    ----------
    stamp_ns : int
        The trigger's header stamp, which the answer must carry.
    trigger : message
        The trigger message (with ``topic``, ``log_time``, ``data``).
    before : list
        The messages to publish first, in order.
    index : int
        Step number from 1.

    """

    __slots__ = ('stamp_ns', 'trigger', 'before', 'index')

    def __init__(self, index, stamp_ns, trigger, before):
        self.index, self.stamp_ns, self.trigger, self.before = index, stamp_ns, trigger, before


def lockstep_steps(messages, trigger_topic, stamped_topics):
    """
    Order a bag's messages into lockstep steps by header stamp; see the module docstring.

    Parameters
    ----------
    messages : iterable
        Messages with ``topic``, ``log_time`` (ns) and ``data`` (CDR bytes), any order.
    trigger_topic : str
        The topic whose messages each start a step (``/odom``).
    stamped_topics : set of str
        The topics whose messages start with a Header (the trigger among them).

    Returns
    -------
    (list of Step, list)
        The steps in stamp order, and what is left after the last trigger (played at
        the end, nothing waited for).

    """
    if trigger_topic not in stamped_topics:
        raise ValueError(f'lockstep trigger {trigger_topic} has no header stamp')
    triggers, stamped, unstamped = {}, {}, []
    for m in sorted(messages, key=lambda m: m.log_time):
        if m.topic in stamped_topics:
            key = (m.topic, header_stamp_ns(m.data))
            if m.topic == trigger_topic:
                triggers.setdefault(key[1], m)
            else:
                stamped.setdefault(key, m)
        else:
            unstamped.append(m)
    others = sorted(stamped.items(), key=lambda kv: (kv[0][1], kv[1].log_time))
    steps, i, j = [], 0, 0
    for n, stamp in enumerate(sorted(triggers), 1):
        trig = triggers[stamp]
        before = []
        while i < len(others) and others[i][0][1] <= stamp:
            before.append(others[i][1])
            i += 1
        while j < len(unstamped) and unstamped[j].log_time <= trig.log_time:
            before.append(unstamped[j])
            j += 1
        steps.append(Step(n, stamp, trig, before))
    rest = [m for _, m in others[i:]] + unstamped[j:]
    return steps, rest


def describe_wait(step, answer_topic, steps_count, stamps_by_topic):
    """
    Say what a lockstep replay waits for and what the bag lacks for it.

    ``stamps_by_topic``: ``{topic: set of header stamps in the bag}`` of the stamped,
    played topics other than the trigger.
    """
    s = step.stamp_ns
    said = (f'waiting for {answer_topic} stamped {s * 1e-9:.9f} s, the answer to '
            f'{step.trigger.topic} stamped {s * 1e-9:.9f} s (step {step.index} of '
            f'{steps_count})')
    sent = sorted({m.topic for m in step.before})
    said += f'; sent for this step: {", ".join(sent + [step.trigger.topic])}'
    missing = [t for t, stamps in sorted(stamps_by_topic.items()) if s not in stamps]
    if missing:
        said += ('; the bag has no ' + ', '.join(missing) + f' stamped {s * 1e-9:.9f} s, '
                 'which a lockstep dp_controller waits for (require_reference)')
    return said
