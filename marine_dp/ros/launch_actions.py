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
What the package's launch files share: a dp_controller that comes back after a crash.

``respawn:=true`` starts dp_controller again ``respawn_delay`` s after its process dies
while the launch runs (a nonzero exit code: a bug, a SIGKILL, the OOM killer); a clean exit,
as at the end of vessel_sim's run, is not restarted.  vessel_sim's ``wrench_timeout`` holds
the thrust at zero meanwhile and says so.  ``snapshot:=FILE`` gives the controller
``snapshot.file``: the restarted process resumes the adaptive estimates the one before
had learned (docs/nodes.md, dp_controller).
"""

from launch.actions import (DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler,
                            TimerAction)
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

#: The launch arguments :func:`controller_node` reads.
ARGUMENTS = (
    ('respawn', 'false', 'Start dp_controller again after its process dies (nonzero exit)',
     ['true', 'false']),
    ('respawn_delay', '2.0', 'Seconds before dp_controller is started again', None),
    ('snapshot', '', "dp_controller's snapshot.file: a restart resumes what it had learned",
     None),
)


def controller_arguments():
    """
    Return the DeclareLaunchArgument actions of :data:`ARGUMENTS`, then their check.

    Put them before every process: a bad ``respawn_delay`` then stops the launch before it
    has started one (launch leaves a process it started running when an action fails).
    """
    def check(context):
        respawn_delay(LaunchConfiguration('respawn_delay').perform(context))
        return []
    return [*(DeclareLaunchArgument(name, default_value=default, description=text,
                                    **({'choices': choices} if choices else {}))
              for name, default, text, choices in ARGUMENTS),
            OpaqueFunction(function=check)]


def respawn_delay(text):
    """
    Return ``respawn_delay`` as seconds, checked.

    Raises
    ------
    ValueError
        Naming the argument, if it is not a finite number >= 0.

    """
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"respawn_delay: must be a number of seconds, got '{text}'") from None
    if not (value >= 0.0 and value != float('inf')):
        raise ValueError(f"respawn_delay: must be a finite number >= 0, got '{text}'")
    return value


def controller_node(parameters):
    """
    Return the action that starts dp_controller with ``parameters`` and the arguments.

    ``parameters`` is the Node's list (files and a dict of values); ``snapshot`` adds
    ``snapshot.file`` when given.  With ``respawn`` a process that dies is followed, after
    ``respawn_delay`` s, by a new one with the same parameters.  (launch's own ``respawn``
    restarts a clean exit too, so a run's end could start a controller as the launch shut
    down.)
    """
    def make(context):
        delay = respawn_delay(LaunchConfiguration('respawn_delay').perform(context))
        respawn = LaunchConfiguration('respawn').perform(context).lower() == 'true'
        snapshot = LaunchConfiguration('snapshot').perform(context)
        values = [{'snapshot.file': snapshot}] if snapshot else []

        def start():
            node = Node(package='marine_dp', executable='dp_controller', output='screen',
                        parameters=[*parameters, *values])
            if not respawn:
                return [node]

            def exited(event, context):
                if event.returncode == 0 or context.is_shutdown:
                    return None
                return [TimerAction(period=delay, actions=start())]
            return [node, RegisterEventHandler(OnProcessExit(
                target_action=node, on_exit=exited, handle_once=True))]
        return start()
    return OpaqueFunction(function=make)
