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
A node's own process, ROS-free: realtime scheduling (the ``realtime_priority`` parameter).

``set_realtime_priority(p)`` puts every thread the process has (the interpreter's, and the
middleware's receive and event threads, which exist once rclpy has started) under Linux's
SCHED_FIFO at priority ``p``; threads started later inherit the policy of the thread that
starts them.  A SCHED_FIFO thread runs as soon as it is runnable, ahead of every normal
thread, so a wake-up for a message is not queued behind other work on a busy core: what it
changes is the tail of the delay (docs/performance.md, Speed).  It needs CAP_SYS_NICE: root, or an
``rtprio`` limit (``/etc/security/limits.conf``); without, the node refuses to start,
naming the parameter.
"""

import os

from marine_dp.core.errors import ConfigError

#: The threads of this process, one directory per thread id (Linux).
TASKS = '/proc/self/task'


def _thread_ids(tasks):
    try:
        return sorted(int(t) for t in os.listdir(tasks))
    except OSError as exc:
        raise ConfigError('realtime_priority', f'cannot list the threads ({exc}): Linux '
                                               'only') from None


def set_realtime_priority(priority, tasks=TASKS):
    """
    Run every thread of this process under SCHED_FIFO at ``priority``; 0 changes nothing.

    Parameters
    ----------
    priority : int
        1 (lowest) to 99; 0 leaves the scheduling as it is (a process started under
        ``chrt`` keeps it).
    tasks : str
        The directory of the process's threads (``/proc/self/task``).

    Returns
    -------
    int
        How many threads were set.

    Raises
    ------
    ConfigError
        'realtime_priority': out of range, not Linux, or not permitted (no CAP_SYS_NICE),
        with what to do.

    """
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise ConfigError('realtime_priority', f'must be an integer in 0..99, got {priority!r}')
    if priority == 0:
        return 0
    if not hasattr(os, 'sched_setscheduler'):
        raise ConfigError('realtime_priority', 'SCHED_FIFO needs Linux')
    done = 0
    for tid in _thread_ids(tasks):
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:
            continue  # a thread that ended meanwhile
        except PermissionError as exc:
            raise ConfigError(
                'realtime_priority',
                f'SCHED_FIFO at {priority} is not permitted ({exc.strerror}): run as root, '
                'give the process CAP_SYS_NICE or raise its rtprio limit '
                '(/etc/security/limits.conf); 0 runs without') from None
        done += 1
    return done


def set_normal_scheduling(tasks=TASKS):
    """Put every thread of this process back under SCHED_OTHER (the normal policy)."""
    for tid in _thread_ids(tasks):
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except ProcessLookupError:
            continue


def scheduling(tasks=TASKS):
    """Return ``{thread id: (policy, priority)}`` of this process's threads (for checks)."""
    out = {}
    for tid in _thread_ids(tasks):
        try:
            out[tid] = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        except ProcessLookupError:
            continue
    return out
