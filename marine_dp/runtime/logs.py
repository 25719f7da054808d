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
The nodes' log throttle: a message's repeats are held back, never a message of another kind.

rclpy throttles per call site.  Every event of a runtime is logged through one call per
severity, so one throttle covered them all: a ``falling behind real time`` WARN hid the
``wrench back after ... s at zero`` WARN that came 2.8 s after it (vessel_sim's 5 s
throttle), and the log said the actuators were at zero wrench until the end of the run.

Here a message's kind is its text with every number replaced by ``#``: the repeats of
``falling behind real time: real-time factor 0.930 (below 0.95)`` are one kind, each
drop reason of each input another.  Each kind is throttled on its own; the first message
of a kind logged after some were held back says how many.
"""

import re
import time

_NUMBER = re.compile(r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?')
#: Kinds tracked at most; beyond, the ones that could log again are forgotten and, if all
#: are still within their period, a new kind shares one throttle (per severity) with the
#: other overflowing kinds (a flood of messages each naming a different frame id).
MAX_KINDS = 256


def kind_of(message):
    """Return ``message`` with every number in it replaced by ``#``: its kind."""
    return _NUMBER.sub('#', message)


class LogThrottle:
    """
    Throttle log messages by severity and kind.

    Parameters
    ----------
    clock : callable, optional
        Seconds on a steady clock (default :func:`time.monotonic`).

    """

    def __init__(self, clock=time.monotonic):
        self._clock = clock
        self._kinds = {}  # (level, kind) -> [last logged (s), period (s), held back since]

    def admit(self, level, message, period):
        """
        Return the text to log now, or None if a message of its kind was within ``period`` s.

        Parameters
        ----------
        level : int
            The severity (any hashable: one throttle per severity and kind).
        message : str
            The message.
        period : float
            Seconds after a logged message of this kind during which its repeats are held
            back (0: none).

        Returns
        -------
        str or None
            ``message``, followed by ``(N more like it held back)`` if N were since the
            last one of its kind logged; None when held back.

        """
        now = self._clock()
        key = (level, kind_of(message))
        if key not in self._kinds and len(self._kinds) >= MAX_KINDS:
            self._forget(now)
            if len(self._kinds) >= MAX_KINDS:
                key = (level, None)
        entry = self._kinds.get(key)
        if entry is not None and now - entry[0] < entry[1]:
            entry[2] += 1
            return None
        held = entry[2] if entry is not None else 0
        self._kinds[key] = [now, period, 0]
        return f'{message} ({held} more like it held back)' if held else message

    def _forget(self, now):
        """Forget the kinds that would log again and have held nothing back."""
        for key in [k for k, (last, period, held) in self._kinds.items()
                    if not held and now - last >= period]:
            del self._kinds[key]
