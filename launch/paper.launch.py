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
The paper's Section 5 loop: vessel_sim, trajectory and dp_controller, one process each.

``ros2 launch marine_dp paper.launch.py`` runs it in real time on vessel_sim's clock (the
other nodes on ``use_sim_time``); ``time_mode:=lockstep`` runs it deterministic and as fast
as the processes go; ``record:=true`` adds the recorder (an MCAP bag at ``bag``);
``respawn:=true`` starts dp_controller again ``respawn_delay`` s after a crash, and
``snapshot:=FILE`` lets it resume what it had learned (``snapshot.file``).  The nodes end
when vessel_sim's run of ``duration`` s is over; the launch ends the recorder 1 s later
(SIGINT: it closes its bag).
"""

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, IncludeLaunchDescription,
                            RegisterEventHandler, TimerAction)
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from marine_dp.ros.launch_actions import controller_arguments, controller_node


def generate_launch_description():
    """Return the launch description of the paper's loop."""
    params_file = LaunchConfiguration('params_file')
    time_mode = LaunchConfiguration('time_mode')
    record = LaunchConfiguration('record')
    period = PythonExpression(['1.0 / float(', LaunchConfiguration('rate'), ')'])
    realtime = PythonExpression(["'", time_mode, "' == 'realtime'"])
    # In real time a recorder in its own process is one more odom subscriber to wait for.
    subscribers = PythonExpression(
        ["2 if '", time_mode, "' == 'realtime' and '", record, "'.lower() == 'true' else 1"])
    # A recording starts at the first step: vessel_sim waits for the recorder's first report
    # (without it, one whose progress it had not yet discovered would miss the first steps).
    recorders = PythonExpression(["1 if '", record, "'.lower() == 'true' else 0"])
    simulator = Node(
        package='marine_dp', executable='vessel_sim', output='screen',
        parameters=[params_file, {'time_mode': time_mode, 'step_period': period,
                                  'duration': LaunchConfiguration('duration'),
                                  'wait_for_subscribers': subscribers,
                                  'wait_for_recorders': recorders}])
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='The params file of the three nodes',
            default_value=PathJoinSubstitution(
                [FindPackageShare('marine_dp'), 'config', 'paper.yaml'])),
        DeclareLaunchArgument('time_mode', default_value='realtime',
                              choices=['realtime', 'lockstep'],
                              description="realtime on vessel_sim's /clock, or lockstep"),
        DeclareLaunchArgument('rate', default_value='1000.0',
                              description='Step, reference and control rate (Hz)'),
        DeclareLaunchArgument('duration', default_value='50.0',
                              description='Simulated seconds before every node ends'),
        DeclareLaunchArgument('record', default_value='false', choices=['true', 'false'],
                              description='Record the run to an MCAP bag'),
        DeclareLaunchArgument('bag', default_value='',
                              description="The bag's path (default: runs/<date>_<time>)"),
        *controller_arguments(),
        IncludeLaunchDescription(
            PathJoinSubstitution([FindPackageShare('marine_dp'), 'launch', 'recorder.launch.py']),
            condition=IfCondition(record),
            launch_arguments={'bag': LaunchConfiguration('bag'), 'all_topics': 'false'}.items()),
        Node(package='marine_dp', executable='trajectory', output='screen',
             parameters=[params_file, {'time_mode': time_mode, 'publish_period': period,
                                       'use_sim_time': realtime}]),
        controller_node([params_file, {'time_mode': time_mode, 'control_period': period,
                                       'use_sim_time': realtime}]),
        simulator,
        RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=[TimerAction(
            period=1.0, actions=[EmitEvent(event=Shutdown(reason='vessel_sim is done'))])])),
    ])
