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
The recorders a lockstep driver waits for (ROS-free): ``vessel_sim`` and the player.

A marine_dp recorder publishes on ``recorder_progress`` the stamp through which it has
written the loop (-1 ns before it has a whole first step; ``RecorderNode.progress_ns``).
A driver that runs faster than real time holds its next step while a recorder it has
heard of is behind what that step needs, so that no recorder falls further behind than
its history holds (a reliable stream loses what its writer's history no longer has when a
reader asks for it again).  One that holds a step for longer than the timeout is left
behind, named, and waited for again from its next report.
"""


class RecorderProgress:
    """
    The recorders heard of and the stamp through which each has written the loop.

    Attributes
    ----------
    progress : dict
        Recorder name (its ``frame_id`` on recorder_progress) -> stamp (ns).
    left : list of str
        The recorders given up on (a timeout), until their next report.

    """

    def __init__(self):
        self.progress = {}
        self.left = []

    def report(self, name, stamp_ns):
        """Take a recorder's progress (ns); one left behind is waited for again."""
        self.progress[name] = stamp_ns
        if name in self.left:
            self.left.remove(name)

    def behind(self, need_ns):
        """Return the names of the recorders whose progress is before ``need_ns``."""
        return [name for name, ns in self.progress.items() if ns < need_ns]

    def leave_behind(self, late, need_ns, timeout_name, timeout_s):
        """Stop waiting for the recorders ``late``; return the ERROR text that says so."""
        for name in late:
            del self.progress[name]
            self.left.append(name)
        return (f'recorder {", ".join(late)} reported no step written at or after '
                f'{need_ns * 1e-9:.6f} s within {timeout_name} {timeout_s} s: going on '
                'without it (its bag may miss messages)')


class ReplayGate:
    """
    When the next step of a lockstep replay may go out, given the recorders' progress.

    The player feeds it the recorders' reports (:attr:`recorders`) and asks, before each
    step and once after the last, with :meth:`check`.  Step k (0-based) of the stamps
    ``s_0 < s_1 < ...`` needs every recorder at ``s_{k - window}`` or later; the steps
    before that need ``s_0``: no step after the first goes out before every recorder has
    the first step whole (as vessel_sim); the end needs the last step.

    Parameters
    ----------
    stamps : list of int
        The steps' stamps (ns), in the order played.
    window : int
        Steps a recorder may be behind (0: recorders are not waited for).
    timeout_s : float
        Wall seconds a recorder may hold one step before it is left behind.
    resend_s : float
        While a recorder lacks the first step: wall seconds after which the first step's
        trigger goes out again (the controller answers a stamp it has answered with the
        same wrench, so a publisher that matched the recorder only after its first message
        still reaches the bag).
    recorders : RecorderProgress, optional
        Where the recorders' reports go (the player's own, kept across loops).

    """

    def __init__(self, stamps, window, timeout_s, resend_s, recorders=None):
        if window < 0:
            raise ValueError(f'recorder window must be >= 0 steps, got {window}')
        self.stamps = list(stamps)
        self.window = int(window)
        self.timeout_s = float(timeout_s)
        self.recorders = RecorderProgress() if recorders is None else recorders
        self._timeout_ns = int(timeout_s * 1e9)
        self._resend_ns = int(resend_s * 1e9)
        self._resent_ns = None

    def need_ns(self, k):
        """Return the stamp every recorder must have written before step ``k`` (or None)."""
        if not self.window or k == 0 or not self.stamps:
            return None
        if k >= len(self.stamps):  # after the last step: all of it
            return self.stamps[-1]
        return self.stamps[max(k - self.window, 0)]

    def check(self, need_ns, since_ns, now_ns):
        """
        Return ``(action, text)`` for a step that needs ``need_ns``, held since ``since_ns``.

        ``action`` is 'go' (no recorder is behind, or those behind are left behind now:
        ``text`` says so), 'resend' (send the first step's trigger again; ``text`` says
        why) or 'wait'.
        """
        late = [] if need_ns is None else self.recorders.behind(need_ns)
        if not late:
            return 'go', ''
        if now_ns - since_ns > self._timeout_ns:
            return 'go', self.recorders.leave_behind(late, need_ns, '--recorder-timeout',
                                                     self.timeout_s)
        if need_ns == self.stamps[0] and now_ns - (self._resent_ns or since_ns) > self._resend_ns:
            self._resent_ns = now_ns
            return 'resend', (f'recorder {", ".join(late)} has not written the first step: '
                              'sending its trigger again')
        return 'wait', ''
