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
The package's two reaches into rclpy's private API, each where rclpy gives no public way.

Kept here, and nowhere else; ``test/test_rclpy_private.py`` fails when rclpy changes under
either, so the workaround is looked at again (or dropped, when upstream fixes it).

* :func:`parameter_override_names`: ``Node._parameter_overrides``.  rclpy keeps the
  overrides a node was started with (params files, ``-p``, ``parameter_overrides``) in
  that private dict and has no accessor; rclcpp has ``NodeOptions::parameter_overrides()``
  (ros2/rclcpp#1907 is about it).  The nodes need the names to refuse an override that
  names no parameter of theirs (a typo) instead of ignoring it.
* :func:`tolerate_half_built_executors`: ``Executor._sigint_gc``.  An executor whose
  ``__init__`` raises (a signal shut the context down a moment before) leaves no
  ``_sigint_gc``, which ``Executor.__del__`` reads: 'Exception ignored ... AttributeError'
  on stderr.  ros2/rclpy#1178 proposed a ``hasattr`` there and was closed.
"""


def parameter_override_names(node):
    """Return the names of the parameter overrides ``node`` was started with (a set)."""
    return set(getattr(node, '_parameter_overrides', {}))


def tolerate_half_built_executors():
    """
    Give rclpy's ``Executor._sigint_gc`` a class default of None.

    An executor whose ``__init__`` ended has its own attribute; only a half-built one sees
    the default, which tells ``__del__`` that there is nothing to destroy.
    """
    from rclpy.executors import Executor
    if not hasattr(Executor, '_sigint_gc'):
        Executor._sigint_gc = None
