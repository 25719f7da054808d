# CyberShip II, NTNU's 1:70 model of a supply ship (L = 1.255 m, B = 0.29 m, 23.8 kg):
# vessel_sim only.  Combine with a controller's and a trajectory's sections (a second
# --params-file, or Scenario.from_files).
#
# Source of the model: R. Skjetne, O. N. Smogeli and T. I. Fossen (2004), "A nonlinear ship
# manoeuvering model: identification and adaptive control with experiments for a model
# ship", Modeling, Identification and Control 25(1):3-27, Table of the identified
# parameters (m, x_g, I_z, added mass, linear and quadratic damping), as reproduced in
# Fossen (2011), Handbook of Marine Craft Hydrodynamics and Motion Control, Sec. 7.
#
# Derived here (no new data):
#   M_RB = [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z]] with m = 23.8, x_g = 0.046,
#          I_z = 1.76;  M_A = -[[X_udot, 0, 0], [0, Y_vdot, Y_rdot], [0, N_vdot, N_rdot]]
#          with X_udot = -2.0, Y_vdot = -10.0, Y_rdot = N_vdot = 0, N_rdot = -1.0;
#          mass_matrix = M_RB + M_A (the simulator derives M_A back from it and rigid_body).
#   D = -[[X_u, 0, 0], [0, Y_v, Y_r], [0, N_v, N_r]] with X_u = -0.72253, Y_v = -0.88965,
#       Y_r = -7.250, N_v = 0.03130, N_r = -1.900 (the linear damping at zero speed, the DP
#       operating point).  Its symmetric part is not positive definite (Y_r is large): the
#       published identification, used as it is.
#   quadratic_damping: the diagonal terms X_|u|u = -1.32742, Y_|v|v = -36.47287,
#       N_|r|r = -0.750 as magnitudes.  Not modelled: the cross terms (Y_|r|v = -0.805,
#       Y_|v|r = -0.845, Y_|r|r = -3.45, N_|v|v = 3.95645, N_|r|v = 0.130, N_|v|r = 0.080)
#       and the cubic X_uuu = -5.86643, which matter at manoeuvring speeds, not in DP.
#   Wind and waves (estimates, no published data for the model): the supply vessel's
#       values (supply_vessel.yaml) Froude-scaled by 1:70 (areas / 70^2, length / 70 is
#       close to the model's 1.255 m, which is used); environment.froude_scale: 70 scales a
#       named sea state.
vessel_sim:
  ros__parameters:
    mass_matrix: [25.8, 0.0, 0.0, 0.0, 33.8, 1.0948, 0.0, 1.0948, 2.76]
    damping_matrix: [0.72253, 0.0, 0.0, 0.0, 0.88965, 7.25, 0.0, -0.0313, 1.9]
    coriolis: true
    rigid_body: [23.8, 0.046, 1.76]
    quadratic_damping: [1.32742, 36.47287, 0.75]
    length_overall: 1.255
    wind:
      coefficients: [0.7, 0.8, 0.1]
      frontal_area: 0.051
      lateral_area: 0.184
    waves:
      drift_coefficients: [0.05, 0.2, 0.02]
    environment:
      froude_scale: 70.0
    integration_step: 0.01
    step_period: 0.01
    # The thrusters (the same lists as thrust_allocator's below: a ROS 2 params file has no
    # YAML anchors, ros2/rcl#563, so the layout is written twice and a test keeps the two
    # equal).  vessel_sim uses them with `input: thrusters`.
    thrusters:
      names: [bow_tunnel, main_port, main_starboard]
      kinds: [tunnel, main, main]
      x: [0.45, -0.499, -0.499]
      y: [0.0, -0.078, 0.078]
      alpha: [1.5707963267948966, 0.0, 0.0]
      f_max: [1.5, 4.06, 4.06]
      f_min: [-1.5, -5.67, -5.67]
      rate: [6.0, 16.0, 16.0]
      azimuth_rate: [0.0, 0.0, 0.0]
      time_constant: [0.25, 0.25, 0.25]

# CyberShip II's actuators without its rudders (the allocator has no rudder model): two main
# propellers and the bow tunnel thruster.  The mains: at (l_x, l_y) = (-0.499, -/+0.078) m
# from the model's origin, thrust T_|n|n n|n| with T+ = 3.65034e-3 and T- = 5.10256e-3
# N/rps^2 (Skjetne, Smogeli and Fossen 2004, Tables 1-2, read from a public reproduction,
# not checked against the paper): f_max 4.06 N and f_min -5.67 N at the highest propeller
# speed of the towing tests, 2000 rpm (reverse gives more: the published coefficients).
# Estimates (no data here; say so when you use them): the bow tunnel thruster 0.45 m
# forward of the origin, +-1.5 N; a first-order lag of 0.25 s for every thruster and a rate
# limit of 4 f_max per second (full thrust in about the lag).  Without the rudders, sway
# comes from the tunnel alone and yaw mostly from it and the mains' 0.078 m arm.
thrust_allocator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock
    thrusters:
      names: [bow_tunnel, main_port, main_starboard]
      kinds: [tunnel, main, main]
      x: [0.45, -0.499, -0.499]
      y: [0.0, -0.078, 0.078]
      alpha: [1.5707963267948966, 0.0, 0.0]
      f_max: [1.5, 4.06, 4.06]
      f_min: [-1.5, -5.67, -5.67]
      rate: [6.0, 16.0, 16.0]
      azimuth_rate: [0.0, 0.0, 0.0]
      time_constant: [0.25, 0.25, 0.25]
    allocation:
      period: 0.01
