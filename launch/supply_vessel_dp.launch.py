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
DP of the supply vessel on its thrusters, through its sensors and the state estimator.

Five processes: vessel_sim (on thrusters, with GNSS, compass and gyro), state_estimator,
thrust_allocator, dp_controller and trajectory (a setpoint at the origin), from the
installed files paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml and
the controller file ``controllers/<controller>.yaml``; ``sea_state`` sets the sea of the
simulator and of the estimator's wave model alike; ``wave_gauge:=true`` adds the
simulator's wave gauge and the estimator's drift model on it (docs/estimation.md);
``wind_feedforward:=true`` adds the simulator's anemometer, the estimator's wind model on
it and the controller's feedforward of the wind force (docs/estimation.md, Feedforward);
``quick_bias:=true`` the estimator's detector of a load change (``bias.reset.enabled``,
docs/estimation.md, A load that steps).  In
real time the others run on vessel_sim's clock; ``time_mode:=lockstep`` is deterministic.
``respawn:=true`` starts dp_controller again ``respawn_delay`` s after a crash (real time),
and ``snapshot:=FILE`` lets the restarted controller resume what it had learned
(``snapshot.file``, docs/nodes.md).  The nodes end when vessel_sim's run of ``duration`` s
is over; the launch ends the recorder 1 s later.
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
    """Return the launch description of the supply vessel's DP loop."""
    config = PathJoinSubstitution([FindPackageShare('marine_dp'), 'config'])
    time_mode = LaunchConfiguration('time_mode')
    sea_state = LaunchConfiguration('sea_state')
    record = LaunchConfiguration('record')
    wave_gauge = LaunchConfiguration('wave_gauge')
    wind_ff = LaunchConfiguration('wind_feedforward')
    quick_bias = LaunchConfiguration('quick_bias')
    realtime = PythonExpression(["'", time_mode, "' == 'realtime'"])
    subscribers = PythonExpression(
        ["2 if '", time_mode, "' == 'realtime' and '", record, "'.lower() == 'true' else 1"])
    recorders = PythonExpression(["1 if '", record, "'.lower() == 'true' else 0"])
    controller = PythonExpression(["'", LaunchConfiguration('controller'), ".yaml'"])
    files = [PathJoinSubstitution([config, 'paper.yaml']),
             PathJoinSubstitution([config, 'vessels', 'supply_vessel.yaml']),
             PathJoinSubstitution([config, 'scenarios', 'station_keeping.yaml']),
             PathJoinSubstitution([config, 'controllers', controller])]

    def values(**more):
        return {'time_mode': time_mode, 'use_sim_time': realtime, **more}

    def follower(executable, **more):
        return Node(package='marine_dp', executable=executable, output='screen',
                    parameters=[*files, values(**more)])
    simulator = Node(
        package='marine_dp', executable='vessel_sim', output='screen',
        parameters=[*files, {'time_mode': time_mode, 'environment.sea_state': sea_state,
                             'duration': LaunchConfiguration('duration'),
                             'sensors.wave.enabled': wave_gauge,
                             'sensors.wind.enabled': wind_ff,
                             'wait_for_subscribers': subscribers,
                             'wait_for_recorders': recorders}])
    return LaunchDescription([
        DeclareLaunchArgument('controller', default_value='supply_vessel',
                              choices=['supply_vessel', 'supply_vessel_pid',
                                       'supply_vessel_backstepping'],
                              description='The controller file (marine_dp_tune wrote them)'),
        DeclareLaunchArgument('sea_state', default_value='moderate',
                              description='A named sea state of environment/sea_states.yaml'),
        DeclareLaunchArgument('time_mode', default_value='realtime',
                              choices=['realtime', 'lockstep'],
                              description="realtime on vessel_sim's /clock, or lockstep"),
        DeclareLaunchArgument('wave_gauge', default_value='false', choices=['true', 'false'],
                              description='A wave gauge and the drift model on it'),
        DeclareLaunchArgument('wind_feedforward', default_value='false',
                              choices=['true', 'false'],
                              description='An anemometer, the wind model and its feedforward'),
        DeclareLaunchArgument('quick_bias', default_value='false', choices=['true', 'false'],
                              description="The estimator's detector of a load change"),
        DeclareLaunchArgument('duration', default_value='300.0',
                              description='Simulated seconds before every node ends'),
        DeclareLaunchArgument('record', default_value='false', choices=['true', 'false'],
                              description='Record the run to an MCAP bag'),
        DeclareLaunchArgument('bag', default_value='',
                              description="The bag's path (default: runs/<date>_<time>)"),
        *controller_arguments(),
        IncludeLaunchDescription(
            PathJoinSubstitution([FindPackageShare('marine_dp'), 'launch', 'recorder.launch.py']),
            condition=IfCondition(record),
            launch_arguments={'bag': LaunchConfiguration('bag'), 'all_topics': 'true'}.items()),
        follower('trajectory'),
        follower('state_estimator', **{'waves.sea_state': sea_state,
                                       'wave_drift.enabled': wave_gauge,
                                       'wind_model.enabled': wind_ff,
                                       'feedforward.wind': wind_ff,
                                       'bias.reset.enabled': quick_bias}),
        follower('thrust_allocator'),
        controller_node([*files, values(**{'feedforward.enabled': wind_ff})]),
        simulator,
        RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=[TimerAction(
            period=1.0, actions=[EmitEvent(event=Shutdown(reason='vessel_sim is done'))])])),
    ])
