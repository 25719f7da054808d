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

"""Input bookkeeping shared by the runtimes: stamp order and drop counts, by reason."""

# Topic names, relative so that a namespace or a remap moves them.  The runtimes label
# their counters with them; the ROS layer subscribes and publishes with them.
ODOM_TOPIC = 'odom'
REFERENCE_TOPIC = 'reference'
WRENCH_TOPIC = 'wrench'
ACHIEVED_TOPIC = 'wrench/achieved'
DISTURBANCE_TOPIC = 'disturbance'
GNSS_TOPIC = 'sensors/gnss'
IMU_TOPIC = 'sensors/imu'
VELOCITY_TOPIC = 'sensors/velocity'
WAVE_TOPIC = 'sensors/wave_elevation'
WIND_TOPIC = 'sensors/wind'
#: The state estimator's estimate of the environment wrench, which dp_controller's
#: feedforward.enabled takes off its command.
FEEDFORWARD_TOPIC = 'estimate/feedforward'
GROUND_TRUTH_TOPIC = 'ground_truth/odom'
#: Lockstep: the simulator's step with the number of messages published per sensor topic.
SENSOR_STEP_TOPIC = 'sensors/step'


class InputError(ValueError):
    """A message that must be dropped; ``reason`` is a short key for the counters."""

    def __init__(self, reason, detail):
        super().__init__(f'{reason}: {detail}')
        self.reason, self.detail = reason, detail


#: A stamp this far from the receiver's clock (ns) is a clock mismatch, not a late message:
#: one of the two nodes runs on the wall clock, the other on vessel_sim's /clock.
CLOCK_MISMATCH_NS = 3600 * 10 ** 9
_MISMATCH_EVERY_NS = 10 * 10 ** 9  # on the receiver's clock, between two such errors


def clock_mismatch_hint(name, stamp_ns, now_ns):
    """Return the one-line error of an input stamped an hour or more from the node's clock."""
    ahead = stamp_ns > now_ns
    who = ("its sender's" if ahead else "this node's")
    return (f'{name}: stamped {abs(stamp_ns - now_ns) * 1e-9:.3g} s '
            f"{'after' if ahead else 'before'} this node's clock: one node runs on the wall "
            "clock, the other on vessel_sim's /clock; start every node but vessel_sim with "
            f'use_sim_time:=true ({who} ros2 run ... --ros-args -p use_sim_time:=true, or the '
            'installed params files, which set it)')


class InputCounter:
    """
    Check the stamps of one input and count what was dropped, by reason.

    Parameters
    ----------
    name : str
        The input's name in counters and warnings (its topic).
    warn : callable, optional
        ``warn(text)`` is called with a one-line reason for every drop (a node passes
        its throttled logger).
    error : callable, optional
        ``error(text)`` is called, at most every 10 s of the receiver's clock, when a stamp
        lies an hour or more from that clock (:func:`clock_mismatch_hint`).

    """

    def __init__(self, name, warn=None, error=None):
        self.name = name
        self.dropped = {}
        self.received = 0
        self.last_stamp_ns = None
        self.clock_mismatches = 0
        self._warn = warn
        self._error = error
        self._mismatch_said_ns = None

    def check_clock(self, stamp_ns, now_ns):
        """Count (and say, throttled) a stamp an hour or more from the clock ``now_ns``."""
        if now_ns is None or abs(stamp_ns - now_ns) < CLOCK_MISMATCH_NS:
            return
        self.clock_mismatches += 1
        said = self._mismatch_said_ns
        if self._error is not None and (said is None or abs(now_ns - said) >= _MISMATCH_EVERY_NS):
            self._mismatch_said_ns = now_ns
            self._error(clock_mismatch_hint(self.name, stamp_ns, now_ns))

    def drop(self, reason, detail):
        """Count a dropped message under ``reason``."""
        self.dropped[reason] = self.dropped.get(reason, 0) + 1
        if self._warn is not None:
            self._warn(f'{self.name}: dropped a message ({reason}: {detail})')

    def decode(self, convert, *args):
        """Return ``convert(*args)``, or None once an InputError is dropped and counted."""
        try:
            return convert(*args)
        except InputError as exc:
            self.drop(exc.reason, exc.detail)
            return None

    def accept_stamp(self, stamp_ns, allow_equal=False, latest_ns=None, now_ns=None):
        """
        Return True if the stamp does not go backwards; else count a drop.

        ``latest_ns``: the latest plausible stamp now (the receiver's clock plus a margin);
        a later one is dropped as 'stamp_future', so one bogus stamp cannot make every
        later message look old.  ``now_ns``: the receiver's clock, for
        :meth:`check_clock` (realtime; None in lockstep).
        """
        self.check_clock(stamp_ns, now_ns)
        if latest_ns is not None and stamp_ns > latest_ns:
            self.drop('stamp_future', f'stamp {stamp_ns} ns after the latest plausible '
                                      f'{latest_ns} ns')
            return False
        last = self.last_stamp_ns
        if last is not None and (stamp_ns < last or (stamp_ns == last and not allow_equal)):
            self.drop('stamp_backwards', f'stamp {stamp_ns} ns again' if stamp_ns == last
                      else f'stamp {stamp_ns} ns after {last} ns')
            return False
        self.last_stamp_ns = stamp_ns
        self.received += 1
        return True

    def total_dropped(self):
        """Return the number of dropped messages."""
        return sum(self.dropped.values())

    def status_values(self):
        """Return ``[(key, value)]`` diagnostics entries of this input."""
        out = [(f'{self.name} received', str(self.received))]
        if self.clock_mismatches:
            out.append((f'{self.name} stamped an hour or more from the clock',
                        str(self.clock_mismatches)))
        out += [(f'{self.name} dropped ({reason})', str(n))
                for reason, n in sorted(self.dropped.items())]
        return out


def seconds_to_ns(seconds):
    """Round seconds to integer nanoseconds."""
    return int(round(seconds * 1e9))


def format_stamp_pairs(pairs):
    """
    Return ``[(stamp_ns, other_ns or None), ...]`` as a /diagnostics value.

    ``'s<-o'`` per pair, comma separated, ``none`` for a missing ``other``; the inverse
    of :func:`parse_stamp_pairs`.
    """
    return ','.join(f'{s}<-{"none" if o is None else o}' for s, o in pairs)


def parse_stamp_pairs(text):
    """Return the ``[(stamp_ns, other_ns or None)]`` that :func:`format_stamp_pairs` wrote."""
    out = []
    for item in filter(None, text.split(',')):
        s, o = item.split('<-')
        out.append((int(s), None if o == 'none' else int(o)))
    return out
