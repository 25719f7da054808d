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
The nodes' protocols, ROS-free: what to publish and when, given decoded inputs.

One runtime class per node role (:mod:`.simulator`, :mod:`.controller`,
:mod:`.trajectory`).  A node decodes each message into model quantities (integer
nanosecond stamps, NED / FRD arrays), hands them to its runtime and publishes the events
it gets back; the runtime holds the lockstep / realtime protocol (which stamp to answer,
resends, the start gate, the watchdog, holding the first pose, the reference buffer), so
it is unit-tested without DDS.  Times are integer nanoseconds; ``now`` is always passed
in, never read.

Events are tuples whose first item names them, e.g. ``('wrench', stamp_ns, tau)``,
``('diagnostics', stamp_ns)`` or ``('log', level, message)`` with the levels of
:mod:`marine_dp.core.safety`.
"""
