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
Parameters of every node and their checks: one schema per node, the single source of truth.

The ROS nodes declare their parameters from :data:`SCHEMAS` (with descriptors and ranges),
and the offline run validates a params file against the same schema, so both read the same
file the same way.  A leaf: nothing here imports the models (the allowed values of a
parameter that names a model's variant are here, and the models take them from here), or
rclpy.
"""

import difflib

from marine_dp.config.param import Param
from marine_dp.core.errors import ConfigError

#: ``disturbance.type``: the disturbance models of core/model.py.
DISTURBANCE_TYPES = ('none', 'constant', 'sinusoids', 'paper')

#: ``reference.type``: the references of core/reference.py.
REFERENCE_TYPES = ('eq48', 'setpoint', 'waypoints')

#: ``integration``: how the adaptive law integrates its estimates (core/controller.py).
INTEGRATIONS = ('forward_euler', 'trapezoidal')

#: ``tau_uses``: which estimates the command uses, before or after their update.
TAU_USES = ('before_update', 'after_update')


# No default here is the paper's: its numbers live in config/paper.yaml only.  A vessel's
# model and a controller's gains are required; everything else defaults to neutral
# (at rest at the origin, no disturbance, station keeping at the origin, no leakage).
_IDENTITY = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]

_TIME_MODES = ('realtime', 'lockstep')
_FRAMES = ('enu', 'ned')

#: The managed (lifecycle) nodes' own parameter: dp_controller and thrust_allocator.
_MANAGED = [
    Param('autostart', True,
          'Lifecycle: configure and activate at start, as an unmanaged node would run '
          '(false: wait unconfigured for the lifecycle_msgs services, e.g. ros2 lifecycle '
          'set <node> configure, then activate)', read_only=True),
]

_COMMON = [
    Param('frame_convention', 'enu',
          "Frames on the wire: 'enu' (REP-103/105: world ENU, body FLU) or 'ned' "
          '(world NED, body FRD); the model works in NED/FRD inside', choices=_FRAMES,
          read_only=True),
    Param('time_mode', 'realtime',
          "'realtime': timers on the node clock; 'lockstep': advance only when the "
          'answer to the current step has arrived (deterministic, as fast as messages flow)',
          choices=_TIME_MODES, read_only=True),
    Param('world_frame_id', '',
          "World frame id on the wire; '' takes the convention's ('odom' or 'odom_ned')",
          read_only=True),
    Param('body_frame_id', '',
          "Body frame id on the wire; '' takes the convention's ('base_link' or "
          "'base_link_frd')", read_only=True),
    Param('diagnostics_period', 1.0,
          'Period of /diagnostics (s; node clock, or stamps in lockstep)', positive=True,
          read_only=True),
    Param('executor', 'events',
          "The executor of the node's own process (ros2 run): 'events' (rclpy's "
          "EventsExecutor, the fastest) or 'single' (the SingleThreadedExecutor)",
          choices=('events', 'single'), read_only=True),
    Param('realtime_priority', 0,
          "SCHED_FIFO priority (1-99) of every thread of the node's process (ros2 run; the "
          "middleware's threads too; dp_demo: the highest its nodes ask for); 0 leaves the "
          'scheduling as it is. Linux, with CAP_SYS_NICE (root, or an rtprio limit); refused '
          'at start without',
          low=0, high=99, read_only=True),
]

#: A vessel's thrusters, one entry per thruster in every list (the allocator and the
#: simulator read the same layout; a ROS 2 params file has no YAML anchors, ros2/rcl#563,
#: so a vessel file writes it in both sections and a test keeps them equal).
_THRUSTERS = [
    Param('thrusters.names', [''], "Thruster names ([''] : none; the wrench acts directly)",
          read_only=True),
    Param('thrusters.kinds', [''], "Per thruster: 'tunnel', 'main' or 'azimuth'",
          read_only=True),
    Param('thrusters.x', [0.0], 'Per thruster: position forward of the origin (m, FRD)',
          read_only=True),
    Param('thrusters.y', [0.0], 'Per thruster: position to starboard (m, FRD)',
          read_only=True),
    Param('thrusters.alpha', [0.0],
          'Per thruster: fixed thrust direction from the bow towards starboard (rad; tunnel '
          'and main; an azimuth starts there)', read_only=True),
    Param('thrusters.f_max', [1.0], 'Per thruster: largest forward thrust (N)',
          read_only=True),
    Param('thrusters.f_min', [0.0],
          'Per thruster: largest reverse thrust as a number <= 0 (N; ignored for an azimuth)',
          read_only=True),
    Param('thrusters.rate', [1.0], 'Per thruster: thrust rate limit (N/s)', read_only=True),
    Param('thrusters.azimuth_rate', [0.0], 'Per thruster: azimuth rate limit (rad/s)',
          read_only=True),
    Param('thrusters.time_constant', [1.0],
          'Per thruster: first-order thrust time constant in the simulator (s)',
          read_only=True),
]

SCHEMAS = {
    'vessel_sim': _COMMON + _THRUSTERS + [
        Param('input', 'wrench',
              "What drives the plant: 'wrench' (tau applied exactly, the paper's mode) or "
              "'thrusters' (thrusters/command through the thrusters' dynamics; lockstep "
              'answers are the commands)', choices=('wrench', 'thrusters'), read_only=True),
        Param('wrench_limit', [1e8, 1e8, 1e10],
              'With input wrench: the largest |tau| per DOF [N, N, N m] a wrench message may '
              "ask; one beyond it is dropped ('out_of_range': no actuator gives it), so a "
              'hostile or broken command cannot drive the plant to overflow',
              lengths=(3,), positive=True),
        Param('thrusters.failure', '',
              "A thruster stuck at zero from thrusters.failure_time on ('': none)",
              read_only=True),
        Param('thrusters.failure_time', 0.0, 'When thrusters.failure fails (s, sim time)',
              low=0.0, read_only=True),
        Param('mass_matrix', _IDENTITY,
              'M of eq. (2), 3x3 row-major, symmetric positive definite (kg, kg m, kg m^2)',
              lengths=(9,), read_only=True, required=True),
        Param('damping_matrix', _IDENTITY, 'D of eq. (2), 3x3 row-major (kg/s, kg m/s, ...)',
              lengths=(9,), read_only=True, required=True),
        Param('initial_eta', [0.0, 0.0, 0.0],
              'Initial pose [north m, east m, yaw] in the model frame (NED)', lengths=(3,),
              read_only=True),
        Param('initial_yaw_unit', 'rad', 'Unit of initial_eta[2]', choices=('rad', 'deg'),
              read_only=True),
        Param('initial_nu', [0.0, 0.0, 0.0],
              'Initial body velocity [u m/s, v m/s, r rad/s] (FRD)', lengths=(3,),
              read_only=True),
        Param('disturbance.type', 'none',
              "Body-frame disturbance d(t): 'none', 'constant' (bias), 'sinusoids' "
              "(bias + components) or 'paper' ([sin t, sin t, sin t])",
              choices=DISTURBANCE_TYPES, read_only=True),
        Param('disturbance.bias', [0.0, 0.0, 0.0], 'Constant disturbance [N, N, N m]',
              lengths=(3,), read_only=True),
        Param('disturbance.amplitude', [0.0, 0.0, 0.0],
              'Sinusoid amplitudes, 3 per component [N, N, N m], component-major',
              read_only=True),
        Param('disturbance.frequency', [0.0, 0.0, 0.0],
              'Sinusoid angular frequencies, 3 per component (rad/s)', read_only=True),
        Param('disturbance.phase', [0.0, 0.0, 0.0],
              'Sinusoid phases, 3 per component (rad)', read_only=True),
        Param('coriolis', False,
              'Add C_RB(nu) nu and C_A(nu_r) nu_r (Fossen 2021, eqs. 6.43, 6.50) from '
              'rigid_body and the added mass mass_matrix - M_RB', read_only=True),
        Param('rigid_body', [0.0, 0.0, 0.0],
              'Rigid body [m kg, x_g m, I_z kg m^2] (used with coriolis)', lengths=(3,),
              read_only=True),
        Param('quadratic_damping', [0.0, 0.0, 0.0],
              'Quadratic damping magnitudes [X_|u|u, Y_|v|v, N_|r|r] on the relative '
              'velocity (N s^2/m^2, N s^2/m^2, N m s^2)', lengths=(3,), low=0.0,
              read_only=True),
        Param('length_overall', 0.0, 'Length of the vessel (m): wind moment arm, wave '
              'RAO and drift scale', low=0.0, read_only=True),
        Param('current.speed', 0.0,
              'Mean ocean current speed (m/s; at most 10: the strongest tidal races run at '
              'about 5)', low=0.0, high=10.0, read_only=True),
        Param('current.direction', 0.0,
              'Direction the current flows towards (rad from north, clockwise)',
              read_only=True),
        Param('current.speed_sigma', 0.0,
              'Gauss-Markov standard deviation of the current speed (m/s; 0: constant)',
              low=0.0, high=5.0, read_only=True),
        Param('current.direction_sigma', 0.0,
              'Gauss-Markov standard deviation of the current direction (rad)', low=0.0,
              read_only=True),
        Param('current.time_constant', 600.0, 'Gauss-Markov time constant of the current (s)',
              positive=True, read_only=True),
        Param('current.step_time', 0.0,
              'A step change of the current at this time (s; 0: none) to current.step_speed '
              'towards current.step_direction', low=0.0, read_only=True),
        Param('current.step_speed', 0.0, 'The current speed after the step (m/s)', low=0.0,
              high=10.0, read_only=True),
        Param('current.step_direction', 0.0,
              'The direction the current flows towards after the step (rad from north)',
              read_only=True),
        Param('wind.speed', 0.0, 'Mean wind speed at 10 m (m/s; at most 100)', low=0.0,
              high=100.0, read_only=True),
        Param('wind.direction', 0.0,
              'Direction the wind comes from (rad from north, clockwise)', read_only=True),
        Param('wind.gust_sigma', 0.0,
              'Gauss-Markov standard deviation of the gusts (m/s; 0: steady wind)',
              low=0.0, high=50.0, read_only=True),
        Param('wind.gust_time_constant', 30.0, 'Gauss-Markov time constant of the gusts (s)',
              positive=True, read_only=True),
        Param('wind.coefficients', [0.0, 0.0, 0.0],
              'Wind coefficients [c_x, c_y, c_n] of C_X = -c_x cos(g), C_Y = c_y sin(g), '
              'C_N = c_n sin(2 g) (Fossen 2021, Sec. 10.1); ships have them below 1.5',
              lengths=(3,), low=0.0, high=10.0, read_only=True),
        Param('wind.frontal_area', 0.0, 'Frontal projected area above water A_FW (m^2)',
              low=0.0, high=1e5, read_only=True),
        Param('wind.lateral_area', 0.0, 'Lateral projected area above water A_LW (m^2)',
              low=0.0, high=1e5, read_only=True),
        Param('waves.hs', 0.0, 'Significant wave height Hs (m; 0: no waves; at most 30)',
              low=0.0, high=30.0, read_only=True),
        Param('waves.tp', 8.0, 'Peak period Tp (s)', positive=True, read_only=True),
        Param('waves.gamma', 3.3,
              'JONSWAP peak enhancement gamma (1: Pierson-Moskowitz); at most 7, where the '
              "normalisation 1 - 0.287 ln(gamma) holds (DNV-RP-C205)", low=1.0, high=7.0,
              read_only=True),
        Param('waves.direction', 0.0,
              'Mean direction the waves come from (rad from north, clockwise)',
              read_only=True),
        Param('waves.spreading', 0.0,
              'Directional spreading exponent s of cos^2s (0: long-crested)', low=0.0,
              read_only=True),
        Param('waves.components', 100, 'Harmonic components of the wave realisation',
              low=1, high=10000, read_only=True),
        Param('waves.drift_coefficients', [0.0, 0.0, 0.0],
              "Newman drift coefficients [c_dx, c_dy, c_dn] (see core/environment.py)",
              lengths=(3,), low=0.0, high=10.0, read_only=True),
        Param('environment.sea_state', '',
              "A named sea state of config/environment/sea_states.yaml ('calm', 'moderate', "
              "'rough'): sets wind.speed, wind.gust_sigma, waves.hs, waves.tp, waves.gamma "
              "and current.speed ('': give them one by one)",
              choices=('', 'calm', 'moderate', 'rough'), read_only=True),
        Param('environment.froude_scale', 1.0,
              'Froude scale lambda of a model-scale vessel: the named sea state is scaled '
              'by it (lengths 1/lambda, speeds and periods 1/sqrt(lambda))', low=1.0,
              read_only=True),
        Param('environment.seed', 0, 'Seed of every random process of the environment',
              low=0, high=2 ** 31 - 1, read_only=True),
        Param('environment.update_period', 0.05,
              'Simulated s between updates of the slowly varying environment (held between)',
              positive=True, high=1.0, read_only=True),
        Param('publish_odom', True,
              "Publish the true state on odom, the topic dp_controller reads; false leaves "
              'odom to a state estimator (the truth stays on ground_truth/odom with sensors)',
              read_only=True),
        Param('sensors.enabled', False,
              'Simulate the sensors (GNSS, gyrocompass, optional gyro and velocity) and '
              'publish them with the ground truth; false: the perfect odom alone',
              read_only=True),
        Param('sensors.gnss.rate', 1.0, 'GNSS rate (Hz)', positive=True, read_only=True),
        Param('sensors.gnss.sigma', 0.0, 'GNSS white noise per axis (m)', low=0.0,
              read_only=True),
        Param('sensors.gnss.bias_sigma', 0.0,
              'GNSS Gauss-Markov bias per axis, standard deviation (m)', low=0.0,
              read_only=True),
        Param('sensors.gnss.bias_time_constant', 600.0, 'GNSS bias time constant (s)',
              positive=True, read_only=True),
        Param('sensors.gnss.latency', 0.0, 'GNSS latency (s)', low=0.0, read_only=True),
        Param('sensors.gnss.dropouts', [0.0, 0.0],
              'GNSS dropouts as pairs [start s, duration s, ...] of simulated time',
              read_only=True),
        Param('sensors.compass.rate', 10.0, 'Gyrocompass rate (Hz)', positive=True,
              read_only=True),
        Param('sensors.compass.sigma', 0.0, 'Gyrocompass white noise (rad)', low=0.0,
              read_only=True),
        Param('sensors.compass.latency', 0.0, 'Gyrocompass latency (s)', low=0.0,
              read_only=True),
        Param('sensors.gyro.enabled', False, 'Measure the yaw rate with the compass',
              read_only=True),
        Param('sensors.gyro.sigma', 0.0, 'Yaw-rate white noise (rad/s)', low=0.0,
              read_only=True),
        Param('sensors.velocity.enabled', False, 'Measure the body velocity [u, v]',
              read_only=True),
        Param('sensors.velocity.rate', 5.0, 'Body-velocity rate (Hz)', positive=True,
              read_only=True),
        Param('sensors.velocity.sigma', 0.0, 'Body-velocity white noise (m/s)', low=0.0,
              read_only=True),
        Param('sensors.wave.enabled', False,
              'Measure the wave elevation at the hull (a wave gauge, on sensors/wave_elevation)',
              read_only=True),
        Param('sensors.wave.rate', 2.0, 'Wave-elevation rate (Hz)', positive=True,
              read_only=True),
        Param('sensors.wave.sigma', 0.05, 'Wave-elevation white noise (m)', low=0.0,
              high=10.0, read_only=True),
        Param('sensors.wave.latency', 0.0, 'Wave-elevation latency (s)', low=0.0,
              read_only=True),
        Param('sensors.wind.enabled', False,
              'Measure the apparent wind at the mast (an anemometer, on sensors/wind)',
              read_only=True),
        Param('sensors.wind.rate', 1.0, 'Apparent-wind rate (Hz)', positive=True,
              read_only=True),
        Param('sensors.wind.sigma', 0.5, 'Apparent-wind white noise per body axis (m/s)',
              low=0.0, high=20.0, read_only=True),
        Param('sensors.wind.latency', 0.0, 'Apparent-wind latency (s)', low=0.0,
              read_only=True),
        Param('integration_step', 0.001, 'RK4 step of the plant (s)', positive=True,
              high=1.0, read_only=True),
        Param('step_period', 0.001,
              'Simulated time between published states (s); in realtime mode also the '
              'wall-clock timer period', positive=True, high=10.0, read_only=True),
        Param('publish_clock', True,
              'Publish /clock with the simulation time and stamp states k * step_period, in '
              'realtime too (run the other nodes with use_sim_time:=true); false stamps '
              'realtime states with the node clock', read_only=True),
        Param('duration', 0.0,
              'Simulated time to run (s): states at 0, step_period, ... before it; 0 runs '
              'until shut down', low=0.0, read_only=True),
        Param('disturbance_decimation', 10,
              'Publish the true disturbance every this many steps (as dp_controller '
              'publishes its estimate every tuning_decimation steps)', low=1, high=1_000_000,
              read_only=True),
        Param('wait_for_subscribers', 1,
              'Start (lockstep, or realtime with publish_clock) when odom (and reference, '
              'if a trajectory publishes it) has this many subscribers and wrench a '
              'publisher, for 0.25 s (2 with a recorder in another process)',
              low=1, high=1000, read_only=True),
        Param('exit_when_done', True,
              'When the run reaches duration, say so on simulation_done and end the process '
              '(exit code 0)', read_only=True),
        Param('lockstep_resend_timeout', 1.0,
              'Lockstep: wall seconds without an answer before the current state is sent '
              'again (liveness only; the results do not depend on it); with publish_clock '
              '(lockstep or realtime), also between resends of the first state to a '
              'recorder that has not written it', positive=True,
              read_only=True),
        Param('recorder_window', 200,
              'Lockstep with publish_clock: how many steps the simulator may be ahead of the '
              'slowest marine_dp recorder (its recorder_progress, the last step it wrote whole); '
              'further ahead, and at the end of the run, it waits (realtime waits at the '
              'first state alone; 0: never waits, in either mode)', low=0,
              high=1_000_000, read_only=True),
        Param('recorder_timeout', 5.0,
              'With publish_clock: wall seconds the simulator holds a step (realtime: the '
              'first) for a recorder that has not written the /clock it needs, before it '
              'goes on without that recorder (an ERROR in the log)', positive=True,
              read_only=True),
        Param('wait_for_recorders', 0,
              'With publish_clock and recorder_window (lockstep or realtime): start only '
              'once this many '
              'marine_dp recorders have reported on recorder_progress (one its graph does '
              'not show yet at the start is not waited for: over a lossy link its progress '
              'publisher can be discovered seconds after its subscriptions; only a recorder '
              'of /clock reports); ignored otherwise', low=0, high=1000, read_only=True),
        Param('first_answer_timeout', 5.0,
              'Realtime with publish_clock: wall seconds the first state waits for its wrench '
              '(sent again every lockstep_resend_timeout) before the run starts with zero '
              'wrench. Over a lossy link discovery can take longer: raise it there',
              positive=True, read_only=True),
        Param('wrench_timeout', 0.5,
              'Realtime: the actuators\' own watchdog. A step whose last wrench (or thruster '
              'command) is older than this (s, on the stamps) is integrated with zero wrench '
              '(zero thrust), with an ERROR on /diagnostics, until a fresh one comes '
              '(0: hold the last one for ever). Lockstep waits instead', low=0.0),
    ],
    'trajectory': _COMMON + [
        Param('reference.type', 'setpoint',
              "'eq48': the paper's eq. (48) family (amplitude, frequency, phase, ramp); "
              "'setpoint': constant pose (station keeping); 'waypoints': reference.setpoint, "
              'then each waypoint in turn by a smooth move (DP trials)',
              choices=REFERENCE_TYPES),
        Param('reference.amplitude', [0.0, 0.0, 0.0],
              'eq48 amplitudes [m, m, yaw in reference.yaw_unit]', lengths=(3,)),
        Param('reference.frequency', 0.0, 'eq48 angular frequency (rad/s)', low=0.0),
        Param('reference.phase', [0.0, 0.0, 0.0],
              'eq48 phases (rad); pi/2 turns sin into the cos of the y row', lengths=(3,)),
        Param('reference.ramp_rate', 1.0, 'c of the start-up ramp 1 - exp(-c t^3) (1/s^3)',
              positive=True),
        Param('reference.yaw_unit', 'rad',
              "Unit of the yaw amplitude. eq. (48) writes [deg], but only 'rad' reproduces "
              'the tables (docs/paper.md)',
              choices=('rad', 'deg')),
        Param('reference.setpoint', [0.0, 0.0, 0.0],
              'Setpoint pose [north m, east m, yaw rad] (NED); the start of waypoints',
              lengths=(3,)),
        Param('reference.waypoints', [0.0, 0.0, 0.0, 0.0],
              'Waypoints as [t s, north m, east m, yaw rad, ...] (4 numbers each; t '
              'increasing): the move to each starts at its t'),
        Param('reference.move_time', 60.0,
              'Duration of each waypoint move (s; minimum-jerk profile)', positive=True),
        Param('exit_on_simulation_done', True,
              'End the process (exit code 0) when vessel_sim says on simulation_done that '
              'its run is over', read_only=True),
        Param('publish_period', 0.001,
              'Wall-clock publish period in realtime mode (s)', positive=True, high=10.0,
              read_only=True),
        Param('lockstep_lookahead', True,
              'Lockstep: publish the references of the next steps (this stamp plus the last '
              'step, and its multiples) ahead, so that they wait at the controller before '
              "their steps' states come; the controller still waits for the exact stamp",
              read_only=True),
        Param('lockstep_batch', 20,
              'Lockstep with lockstep_lookahead: how many steps ahead one reference message '
              'carries (its points), sent whenever the next step has none yet; 1 sends one '
              'a step', low=1, high=1000, read_only=True),
    ],
    'dp_controller': _COMMON + _MANAGED + [
        Param('k1', [1.0, 1.0, 1.0], 'K1 of eq. (8), diagonal, positive (1/s)',
              lengths=(3,), positive=True, required=True),
        Param('k2', [1.0, 1.0, 1.0],
              'K2 of eq. (24): 3 entries (diagonal) or 9 (row-major, symmetric positive '
              'definite)', lengths=(3, 9), required=True),
        Param('gamma', [1.0] * 9,
              'Gamma of eq. (25), diagonal, positive', lengths=(9,), positive=True,
              required=True),
        Param('psi', [1.0, 1.0, 1.0], 'psi of eq. (26), diagonal, positive', lengths=(3,),
              positive=True, required=True),
        Param('psi_l', [1.0, 1.0, 1.0],
              'psi_l of eqs. (27)-(28), diagonal, positive: 3 entries for every harmonic, '
              'or 3*harmonics entries', positive=True, required=True),
        Param('harmonics', 1, 'Harmonic limit h of eq. (19) (h >= 0)', low=0, high=200,
              read_only=True, required=True),
        Param('theta0', [0.0] * 9,
              'Initial estimate of theta = [m11 m22 m23 m33 d11 d22 d23 d32 d33]',
              lengths=(9,), read_only=True),
        Param('control_period', 0.001,
              'Control period (s); at most 0.02 (50 Hz), the slowest rate the robustness '
              'study covers', positive=True, high=0.02, read_only=True),
        Param('discretisation.integration', 'forward_euler',
              "How eqs. (25)-(28) are integrated over a period: 'forward_euler' (rates at "
              "this sample, held) or 'trapezoidal' (mean of this and the last sample)",
              choices=INTEGRATIONS, read_only=True),
        Param('discretisation.tau_uses', 'after_update',
              "Whether tau uses the estimates 'before_update' or 'after_update' of this "
              'sample', choices=TAU_USES, read_only=True),
        Param('adaptation.normalisation', 0.0,
              'Normalised-gradient constant kappa: rates divided by 1 + kappa |regressor|^2 '
              '(0: the paper law)', low=0.0),
        Param('adaptation.leakage', 0.0,
              'sigma-modification leakage sigma (1/s) towards the initial estimates '
              '(0: the paper law)', low=0.0),
        Param('adaptation.output_gain', [1.0, 1.0, 1.0],
              'Lambda, diagonal, positive: the Fourier weights move at psi_j Lambda_i in '
              'output DOF i (the package extension of eqs. 26-28, docs/tuning.md; ones: the '
              "paper's law). Sets how fast d_hat may move in N/s and N m/s per (m/s, rad/s) "
              'of z2', lengths=(3,), positive=True),
        Param('adaptation.e_modification', 0.1,
              'e-modification nu (s/m): leakage nu |z2| towards the initial estimates, fading '
              'with the error; keeps the sampled law bounded (docs/robustness.md). 0: the '
              "paper's law", low=0.0),
        Param('safety.max_wrench', [1.0e6, 1.0e6, 1.0e6],
              'Supervisor: |tau| limit per DOF [N, N, N m]; the command is clipped to it and '
              'the estimates held while clipped', lengths=(3,), positive=True),
        Param('safety.max_tracking_error', [100.0, 100.0, 3.2],
              'Supervisor: |z1| per DOF [m, m, rad] beyond which adaptation is frozen (ERROR) '
              'until every error is below half of it', lengths=(3,), positive=True),
        Param('safety.max_parameter_estimate', 1.0e4,
              'Supervisor: plausibility bound on every |theta_hat_i|; beyond it the estimates '
              'are reset to theta0 (ERROR)', positive=True),
        Param('safety.max_fourier_weight', 1.0e4,
              'Supervisor: plausibility bound on every Fourier weight |W_ij| (N); beyond it '
              'the estimates are reset (ERROR)', positive=True),
        Param('safety.health_window', 5.0,
              'Supervisor: window (s of controller time) of the health monitor that warns of '
              'a growing error, saturation and drifting estimates', positive=True),
        Param('safety.anti_windup_threshold', 0.05,
              'Anti-windup: hold the estimates on a sample after a command the thrusters '
              'fell short of by more than this share of |tau| (the allocation residual, '
              'as wrench/achieved reports it); 0: off', low=0.0),
        Param('input_timeout', 0.5,
              'Odometry or reference older than this (s, node clock) counts as lost',
              positive=True),
        Param('tuning_decimation', 10,
              'Publish z1, z2, d_hat, theta_hat and the Fourier weights every this many steps',
              low=1, high=1_000_000, read_only=True),
        Param('realtime_trigger', 'odometry',
              "Realtime: run the law on each fresh 'odometry' message (the wrench stamped "
              "with it; a watchdog at control_period enforces the timeouts) or on a 'timer' "
              'at control_period', choices=('odometry', 'timer'), read_only=True),
        Param('exit_on_simulation_done', True,
              'End the process (exit code 0) when vessel_sim says on simulation_done that '
              'its run is over', read_only=True),
        Param('require_reference', True,
              'Lockstep: wait for the reference of each step; false holds the first pose '
              'when no trajectory runs', read_only=True),
        Param('controller.type', 'paper',
              "The law: 'paper' (the paper's adaptive backstepping law), 'backstepping' (the "
              "same law without adaptation: theta_hat held at theta0, harmonics 0) or 'pid' "
              '(a nonlinear PID with reference feedforward from theta0 and integral '
              "anti-windup; see core/baselines.py) or 'du2018' (OUR RECONSTRUCTION of the "
              "comparison controller of the paper's Table 2, Du et al. 2018; core/du2018.py)",
              choices=('paper', 'backstepping', 'pid', 'du2018'), read_only=True),
        Param('pid.kp', [0.0, 0.0, 0.0],
              'PID proportional gains (N/m, N/m, N m/rad); > 0 for controller.type pid',
              lengths=(3,), low=0.0),
        Param('pid.ki', [0.0, 0.0, 0.0],
              'PID integral gains (N/(m s), N/(m s), N m/(rad s))', lengths=(3,), low=0.0),
        Param('pid.kd', [0.0, 0.0, 0.0],
              'PID derivative gains on nu - nu_d (N s/m, N s/m, N m s/rad); > 0 for pid',
              lengths=(3,), low=0.0),
        Param('pid.integral_limit', [1.0, 1.0, 1.0],
              'Anti-windup: the bound of each integral of the error (m s, m s, rad s)',
              lengths=(3,), positive=True),
        Param('du2018.k1', [0.0, 0.0, 0.0],
              'du2018 (a reconstruction): K1, diagonal (1/s); > 0 for controller.type du2018',
              lengths=(3,), low=0.0, read_only=True),
        Param('du2018.k2', [0.0, 0.0, 0.0],
              'du2018 (a reconstruction): K2, diagonal; > 0 for controller.type du2018',
              lengths=(3,), low=0.0, read_only=True),
        Param('du2018.g', [0.0] * 12,
              'du2018 (a reconstruction): diagonal of G of the disturbance model xi_dot = '
              'G xi + L d (1/s), < 0, four per DOF', lengths=(12,), read_only=True),
        Param('du2018.l', [0.0] * 36,
              'du2018 (a reconstruction): L (12 x 3, row-major) of the disturbance model',
              lengths=(36,), read_only=True),
        Param('du2018.q_alpha', [0.0, 0.0, 0.0],
              'du2018 (a reconstruction): Q_alpha_i = q_alpha[i] I_6, the adaptation gain of '
              'row i of M and D', lengths=(3,), low=0.0, read_only=True),
        Param('du2018.q_kappa', [0.0, 0.0, 0.0],
              'du2018 (a reconstruction): Q_kappa_i = q_kappa[i] I_228, the adaptation gain '
              'of the disturbance parameters of DOF i', lengths=(3,), low=0.0, read_only=True),
        Param('du2018.alpha_bound', 1000.0,
              'du2018 (a reconstruction): projection radius of each alpha_hat_i (ours)',
              positive=True, read_only=True),
        Param('du2018.kappa_bound', 1000.0,
              'du2018 (a reconstruction): projection radius of each kappa_hat_i (ours)',
              positive=True, read_only=True),
        Param('actuation_feedback', False,
              'Read wrench/achieved (the thrust_allocator\'s) and feed the allocation '
              'residual to the anti-windup (safety.anti_windup_threshold); in lockstep each '
              'step then waits for the achieved wrench of the step before', read_only=True),
        Param('feedforward.enabled', False,
              "Take the state estimator's estimate/feedforward (its estimate of the "
              'environment wrench: state_estimator feedforward.*) off each command; in '
              'lockstep each step then waits for the feedforward of its stamp',
              read_only=True),
        Param('feedforward.timeout', 1.0,
              'Realtime: a feedforward older than this (s, node clock) is not used (zero, '
              'WARN)', positive=True, read_only=True),
        Param('snapshot.file', '',
              "Where to keep a snapshot of the controller's adaptive estimates (theta_hat, "
              'the Fourier weights; the PID: its integral), written atomically every '
              'snapshot.period; at start a snapshot there of the same vessel and controller '
              'configuration, at most snapshot.max_age old, is resumed instead of theta0 '
              "(a controller restarted after a crash); its directory is made if missing; '' "
              'keeps none', read_only=True),
        Param('snapshot.period', 5.0,
              'How often the snapshot is written (s, the steps\' stamps)', positive=True,
              read_only=True),
        Param('snapshot.max_age', 60.0,
              'A snapshot older than this (s, wall clock) is not resumed', positive=True,
              read_only=True),
    ],
}

SCHEMAS['state_estimator'] = _COMMON + [
    Param('control_period', 0.1,
          'Estimate period (s): one prediction and one odometry per period; in lockstep the '
          "simulator's step_period", positive=True, high=1.0, read_only=True),
    Param('model.mass_matrix', _IDENTITY,
          "The observer's M, 3x3 row-major, symmetric positive definite (kg, kg m, kg m^2)",
          lengths=(9,), read_only=True, required=True),
    Param('model.damping_matrix', _IDENTITY,
          "The observer's linear damping D, 3x3 row-major (kg/s, kg m/s, kg m^2/s)",
          lengths=(9,), read_only=True, required=True),
    Param('model.quadratic_damping', [0.0, 0.0, 0.0],
          "The observer's quadratic damping [X_|u|u, Y_|v|v, N_|r|r] magnitudes",
          lengths=(3,), low=0.0, read_only=True),
    Param('waves.sea_state', '',
          "Tune the wave model to a named sea state (config/environment/sea_states.yaml: "
          "its Hs and Tp, Froude-scaled by waves.froude_scale); '': waves.hs and waves.tp",
          choices=('', 'calm', 'moderate', 'rough'), read_only=True),
    Param('waves.froude_scale', 1.0, 'Froude scale of the named sea state (as vessel_sim)',
          low=1.0, read_only=True),
    Param('waves.hs', 0.0, 'Significant wave height of the wave model (m)', low=0.0,
          read_only=True),
    Param('waves.tp', 0.0, 'Peak period of the wave model (s); 0: no wave filtering',
          low=0.0, read_only=True),
    Param('waves.length', 1.0, 'Hull length (m): how the hull averages short waves out',
          positive=True, read_only=True),
    Param('waves.damping', 0.1, 'Relative damping lambda of the wave model', positive=True,
          high=1.0, read_only=True),
    Param('bias.time_constant', [1000.0, 1000.0, 1000.0],
          'Time constants T_b of the bias force (s)', lengths=(3,), positive=True,
          read_only=True),
    Param('bias.noise', [1.0, 1.0, 1.0],
          'Process noise intensity of the bias force (N/sqrt(s), N/sqrt(s), N m/sqrt(s)): '
          'how fast the unmodelled forces may change', lengths=(3,), positive=True,
          read_only=True, required=True),
    Param('bias.reset.enabled', False,
          "Widen the covariance of the bias, position and velocity when the GNSS "
          "innovations' mean over "
          'bias.reset.window says the load changed (a current that turns), so that the bias '
          'follows it sooner; measured, with what it costs, in docs/estimation.md (A load '
          'that steps)',
          read_only=True),
    Param('bias.reset.window', 60.0,
          "Time constant of the innovations' mean (s), and the least time between two "
          'detections', positive=True, high=3600.0, read_only=True),
    Param('bias.reset.threshold', 20.0,
          "Detection bound on the mean's normalised square (chi-square, 2 dof; 20 is "
          'beyond its 99.99 % point)', positive=True, read_only=True),
    Param('bias.reset.sigma', [1.0e5, 1.0e5, 1.0e6],
          "Standard deviations added to the bias at a detection (N, N, N m; NED): about "
          'the load change to follow', lengths=(3,), positive=True, read_only=True),
    Param('bias.reset.position_sigma', 1.0,
          'Standard deviation added to the horizontal position at a detection (m)',
          low=0.0, read_only=True),
    Param('bias.reset.velocity_sigma', 0.2,
          'Standard deviation added to the horizontal velocity at a detection (m/s)',
          low=0.0, read_only=True),
    Param('bias.reset.spread_window', 0.0,
          "Time constant (s) of the innovations' mean's own spread, added to its "
          'covariance in the detection statistic (a sea whose innovations are not white); '
          '0: left out', low=0.0, high=86400.0, read_only=True),
    Param('bias.reset.spread_gate', 5.0,
          "The fixes whose statistic is below it enter the mean's spread", positive=True,
          read_only=True),
    Param('wave_drift.enabled', False,
          'Add the wave drift force of the measured wave elevation (sensors/wave_elevation) '
          "to the model's input: Newman's approximation with wave_drift.coefficients",
          read_only=True),
    Param('wave_drift.coefficients', [0.0, 0.0, 0.0],
          "The drift model's coefficients [c_dx, c_dy, c_dn] (as vessel_sim's "
          'waves.drift_coefficients; the hull length is waves.length)', lengths=(3,),
          low=0.0, high=10.0, read_only=True),
    Param('wave_drift.direction', 0.0,
          'Mean direction the waves come from (rad from north, clockwise; as vessel_sim)',
          read_only=True),
    Param('wave_drift.timeout', 2.0,
          'Without a wave elevation for this long (s) the drift input is zero (WARN)',
          positive=True, read_only=True),
    Param('wind_model.enabled', False,
          'Add the wind force of the measured apparent wind (sensors/wind) to the '
          "model's input: Fossen's coefficient form with wind_model.coefficients and areas",
          read_only=True),
    Param('wind_model.coefficients', [0.0, 0.0, 0.0],
          "The wind model's coefficients [c_x, c_y, c_n] (as vessel_sim's wind.coefficients; "
          'the hull length is waves.length)', lengths=(3,), low=0.0, high=10.0,
          read_only=True),
    Param('wind_model.frontal_area', 0.0, 'Frontal projected area above water A_FW (m^2)',
          low=0.0, read_only=True),
    Param('wind_model.lateral_area', 0.0, 'Lateral projected area above water A_LW (m^2)',
          low=0.0, read_only=True),
    Param('wind_model.timeout', 3.0,
          'Without an apparent wind for this long (s) the wind input is zero (WARN)',
          positive=True, read_only=True),
    Param('feedforward.bias', False,
          'Put the bias estimate (body frame) into estimate/feedforward, the wrench '
          "dp_controller's feedforward.enabled takes off its command", read_only=True),
    Param('feedforward.wind', False,
          "Put the wind model's force into estimate/feedforward (needs wind_model.enabled)",
          read_only=True),
    Param('feedforward.wave_drift', False,
          "Put the drift model's force into estimate/feedforward (needs wave_drift.enabled)",
          read_only=True),
    Param('feedforward.time_constant', 0.0,
          'Time constant of the first-order low-pass on estimate/feedforward (s); 0: none',
          low=0.0, high=1000.0, read_only=True),
    Param('velocity_noise', [1e-4, 1e-4, 1e-4],
          'Process noise intensity on nu_dot (m/s^2/sqrt(s), m/s^2/sqrt(s), rad/s^2/sqrt(s))',
          lengths=(3,), positive=True, read_only=True),
    Param('innovation.gate', 25.0,
          'A measurement whose normalised innovation squared exceeds this is rejected '
          '(25: beyond the 99.999 % point of chi-square with 1 and 2 dof)', positive=True,
          read_only=True),
    Param('innovation.reset_after', 5,
          'This many rejected measurements of a sensor in a row restart the filter at the '
          'latest fix and heading (ERROR)', low=1,
          high=1000, read_only=True),
    Param('dead_reckoning.warn_after', 5.0,
          'WARN when no GNSS fix has been used for this long (s)', positive=True,
          read_only=True),
    Param('dead_reckoning.error_after', 30.0,
          'ERROR when no GNSS fix has been used for this long (s)', positive=True,
          read_only=True),
    Param('future_tolerance', 0.1,
          'Realtime: a measurement stamped more than this (s) after the node clock is '
          'dropped (from the future)', positive=True, read_only=True),
    Param('exit_on_simulation_done', True,
          'End the process (exit code 0) when vessel_sim says on simulation_done that its '
          'run is over', read_only=True),
]

SCHEMAS['thrust_allocator'] = _COMMON + _MANAGED + _THRUSTERS + [
    Param('allocation.period', 0.1,
          'Time between wrench commands (s): the step of the rate limits', positive=True,
          high=10.0, read_only=True),
    Param('allocation.solver', 'daqp', "QP solver: 'daqp' or 'slsqp' (scipy; slower)",
          choices=('daqp', 'slsqp'), read_only=True),
    Param('allocation.slack_weight', 1.0e4,
          'Weight of the residual of an unreachable wrench against the thrust (heading '
          'weighted 1000 times more)', positive=True, read_only=True),
    Param('allocation.unavailable', [''],
          "Thrusters the allocation leaves out (commanded zero), e.g. one known to have "
          "failed; [''] : none", read_only=True),
]

SCHEMAS['recorder'] = [
    Param('output', '',
          "Bag directory to create; '' makes runs/marine_dp_<date-time>", read_only=True),
    Param('topics', [''],
          "Topics to record; [''] records every topic the package publishes, /clock and "
          '/diagnostics', read_only=True),
    Param('all_topics', False, 'Also record every other topic discovered', read_only=True),
    Param('compression', 'zstd', 'MCAP chunk compression', choices=('zstd', 'lz4', 'none'),
          read_only=True),
    Param('chunk_size', 1 << 20, 'Bytes per MCAP chunk (a complete chunk is on disk)',
          low=4096, high=1 << 30, read_only=True),
    Param('max_bag_size', 0,
          "Bytes on disk after which the bag goes on in a new file <name>_<i>.mcap, as "
          "rosbag2's max_bag_size (0: one file); metadata.yaml lists every file", low=0,
          read_only=True),
    Param('max_bag_duration', 0.0,
          "Seconds of log time (the node clock) after which the bag goes on in a new file, "
          "as rosbag2's max_bag_duration (0: one file)", low=0.0, read_only=True),
    Param('discovery_period', 0.5, 'Wall seconds between looks for new topics',
          positive=True, read_only=True),
    Param('qos_depth', 1000, 'History depth of the recording subscriptions', low=1,
          high=1_000_000, read_only=True),
    Param('publish_progress', True,
          'When /clock or a stamped topic of wait_for_publishers is recorded: publish '
          'recorder_progress (std_msgs/Header: the stamp through which those recorded are '
          'all written, frame_id this recorder), which a lockstep vessel_sim waits for (its '
          'recorder_window), as does a lockstep replay (marine_dp_player --lockstep)',
          read_only=True),
    Param('wait_for_publishers', ['odom', 'wrench', '/clock'],
          'With publish_progress: the first report (-1 ns, which a lockstep vessel_sim waits '
          'for before its first step) goes out only once each of these recorded topics has a '
          'matched publisher and every publisher the graph shows on a recorded topic is '
          "matched; [''] waits for the second alone", read_only=True),
    Param('wait_for_matched', [''],
          'With publish_progress: recorded topics that must also have a matched publisher '
          'before the first report, though the progress does not step with them (the '
          "trajectory's references, sent ahead in batches), so that a publisher discovered "
          "late loses none of its first messages: [reference] for a loop with a trajectory; "
          "[''] for none", read_only=True),
    Param('source_timestamps', True,
          'Take the publish time from the message info (the DDS source timestamp); false '
          "uses the receive time: rclpy 7.1's EventsExecutor fails on message-info "
          'callbacks (SystemError), so the one-process bringup turns this off',
          read_only=True),
]

#: Offline-run settings (not a node; a section of the same params file).
SCHEMAS['offline_run'] = [
    Param('duration', 60.0, 'Simulated horizon (s)', positive=True),
    Param('control', 'continuous',
          "'continuous': the paper's continuous-time law, integrated with the plant; "
          "'sampled': controller at dp_controller.control_period with zero-order hold",
          choices=('continuous', 'sampled')),
    Param('integration_step', 0.001, 'Fixed RK4 step of the continuous run (s)',
          positive=True),
    Param('l2_norm', 'integral',
          "How the tables' L2 norm is computed: 'integral' sqrt(int z^2 dt) or 'rms' "
          'sqrt(mean z^2)', choices=('integral', 'rms')),
    Param('harmonics_sweep', [],
          "Harmonic limits of Table 1; [] runs dp_controller's harmonics alone"),
]


def defaults(node):
    """Return ``{name: default}`` of a node's schema."""
    return {p.name: p.default for p in SCHEMAS[node]}


def validate(node, values):
    """
    Check a node's parameter values against its schema.

    Parameters
    ----------
    node : str
        A key of :data:`SCHEMAS`.
    values : dict
        ``{dotted_name: value}``; missing names take their defaults (a required one
        must be there); ``use_sim_time``, every ROS node's own parameter and no part of
        the schema, is left out.

    Returns
    -------
    dict
        Every parameter of the node, converted and checked.

    Raises
    ------
    ConfigError
        On an unknown key (naming the closest known one), a missing required key or a
        bad value, naming it.

    """
    schema = {p.name: p for p in SCHEMAS[node]}
    unknown = sorted(set(values) - set(schema) - {'use_sim_time'})
    if unknown:
        raise ConfigError(f'{node}.{unknown[0]}', unknown_message(unknown[0], schema))
    out = {name: p.check(values[name]) for name, p in schema.items()
           if values.get(name) is not None}
    for name, p in schema.items():
        if name in out:
            continue
        if p.required:
            raise ConfigError(f'{node}.{name}', 'required: no value given (the params file '
                                                'must set it; config/paper.yaml has an '
                                                'example)')
        out[name] = p.default
    return {name: out[name] for name in schema}


def unknown_message(name, known):
    """Return why ``name`` is refused: no such parameter, and the closest of ``known``."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ''
    return f'no such parameter{hint} (known: {", ".join(sorted(known))})'
