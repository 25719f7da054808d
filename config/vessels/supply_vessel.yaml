# An offshore supply vessel, L = 76.2 m, m = 6000 t: the DP model of Fossen's MSS toolbox
# and PythonVehicleSimulator (supply.m / supply.py), vessel_sim only.  Combine with a
# controller's and a trajectory's sections.
#
# Source of the model: T. I. Fossen, S. I. Sagatun and A. J. Sorensen (1996),
# "Identification of dynamically positioned ships", Control Engineering Practice 4(3):
# 369-376, in the bis system (Fossen 2021, App. D):
#   Mbis = [[1.1274, 0, 0], [0, 1.8902, -0.0744], [0, -0.0744, 0.1278]]
#   Dbis = [[0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]]
# Derived here: M = m T^-1 Mbis T^-1, D = m sqrt(g / L) T^-1 Dbis T^-1 with
# T^-1 = diag(1, 1, L), m = 6.0e6 kg, L = 76.2 m, g = 9.81 m/s^2 (as supply.py does),
# rounded to 6 significant digits.  M includes the added mass and the source does not
# separate it from the rigid body, so there are no Coriolis terms (coriolis: false); the
# damping is linear (the model is identified at DP speeds).
#
# Estimates (no data in the source; say so when you use them): projected areas above
# water A_FW = 250 m^2 (beam about 18.8 m times 13 m of superstructure) and A_LW = 900 m^2;
# wind coefficients c_x, c_y, c_n = 0.7, 0.8, 0.1, within the ranges Fossen (2021,
# Sec. 10.1) gives for ships from Isherwood's data; drift coefficients
# c_dx, c_dy, c_dn = 0.05, 0.2, 0.02, which give a mean beam-sea drift of about 90 kN at
# Hs = 3 m, the order of magnitude of published PSV drift forces.
vessel_sim:
  ros__parameters:
    mass_matrix: [6764400.0, 0.0, 0.0, 0.0, 11341200.0, -34015700.0, 0.0, -34015700.0,
                  4452380000.0]
    damping_matrix: [77071.1, 0.0, 0.0, 0.0, 254679.0, -2034160.0, 0.0, -672585.0,
                     385007000.0]
    coriolis: false
    length_overall: 76.2
    wind:
      coefficients: [0.7, 0.8, 0.1]
      frontal_area: 250.0
      lateral_area: 900.0
    waves:
      drift_coefficients: [0.05, 0.2, 0.02]
    integration_step: 0.05
    step_period: 0.1
    # The thrusters (the same lists as thrust_allocator's below: a ROS 2 params file has no
    # YAML anchors, ros2/rcl#563, so the layout is written twice and a test keeps the two
    # equal).  vessel_sim uses them with `input: thrusters`.
    thrusters:
      names: [bow_1, bow_2, stern_1, stern_2, main_starboard, main_port]
      kinds: [tunnel, tunnel, tunnel, tunnel, main, main]
      x: [30.0, 22.0, -22.0, -30.0, -38.1, -38.1]
      y: [0.0, 0.0, 0.0, 0.0, 8.0, -8.0]
      alpha: [1.5707963267948966, 1.5707963267948966, 1.5707963267948966,
              1.5707963267948966, 0.0, 0.0]
      f_max: [200000.0, 200000.0, 200000.0, 200000.0, 798720.0, 798720.0]
      f_min: [-200000.0, -200000.0, -200000.0, -200000.0, -798720.0, -798720.0]
      rate: [200000.0, 200000.0, 200000.0, 200000.0, 798720.0, 798720.0]
      azimuth_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      time_constant: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

# The thrusters as built (docs/tuning.md, The vessel): supply.py since 2024-03 (Fossen's
# PythonVehicleSimulator, Fossen 2021 Ch. 11.2) and MSS's DP example: two bow and two stern
# tunnel thrusters at x = 30, 22, -22, -30 m, and two main propellers aft whose lateral
# arms are +/-8 m, inside the hull's beam of about 18 m.  Thrust K n |n| with K = 3.2
# (tunnels) and 31.2 (mains) N/rpm^2 and n_max = 250 and 160 rpm: f_max = 200 kN and
# 798.72 kN, the same in reverse.  Estimated (not in the sources): the mains' x = -L/2
# (MSS's example; it gives them no yaw arm of their own), the thrust rate of f_max per
# second and the first-order lag of 1 s (supply.py's propeller-speed time constant).  The
# four-thruster layout of supply.py of 2022, whose mains sit at +/-L/2 = 38.1 m to each
# side (several times the yaw authority of this hull), is vessels/supply_vessel_2022_layout
# .yaml, under its own name.
thrust_allocator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock
    thrusters:
      names: [bow_1, bow_2, stern_1, stern_2, main_starboard, main_port]
      kinds: [tunnel, tunnel, tunnel, tunnel, main, main]
      x: [30.0, 22.0, -22.0, -30.0, -38.1, -38.1]
      y: [0.0, 0.0, 0.0, 0.0, 8.0, -8.0]
      alpha: [1.5707963267948966, 1.5707963267948966, 1.5707963267948966,
              1.5707963267948966, 0.0, 0.0]
      f_max: [200000.0, 200000.0, 200000.0, 200000.0, 798720.0, 798720.0]
      f_min: [-200000.0, -200000.0, -200000.0, -200000.0, -798720.0, -798720.0]
      rate: [200000.0, 200000.0, 200000.0, 200000.0, 798720.0, 798720.0]
      azimuth_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      time_constant: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    allocation:
      period: 0.1

# The state estimator's model of this vessel: the same M and D as vessel_sim's (written
# twice: no YAML anchors in ROS 2 params files, ros2/rcl#563; a test keeps them equal).
# Its tuning, chosen here by measurement (README, State estimation; not from a source):
# the bias may change by about 1 kN (x, y) and 100 kN m (yaw) per sqrt(s); the wave model
# takes the hull length for the wave motion's size and the sea state a scenario names
# (waves.sea_state, or waves.hs and waves.tp).  Its drift model (off unless a scenario
# turns it on with a wave gauge: vessel_sim sensors.wave.enabled, wave_drift.enabled) has
# the hull's drift coefficients, vessel_sim's waves.drift_coefficients (a test keeps them
# equal; docs/estimation.md measures the model with them 30 % off).  Its wind model (off
# unless a scenario turns it on with an anemometer: vessel_sim sensors.wind.enabled,
# wind_model.enabled) has vessel_sim's wind coefficients and areas (estimates, above; a
# test keeps them equal).
state_estimator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock
    model:
      mass_matrix: [6764400.0, 0.0, 0.0, 0.0, 11341200.0, -34015700.0, 0.0, -34015700.0,
                    4452380000.0]
      damping_matrix: [77071.1, 0.0, 0.0, 0.0, 254679.0, -2034160.0, 0.0, -672585.0,
                       385007000.0]
    waves:
      length: 76.2
    bias:
      noise: [1000.0, 1000.0, 100000.0]
      # A load change found in the GNSS innovations widens the bias (docs/estimation.md, A
      # load that steps): sigma about the change a 0.4 m/s current makes on the beam
      # (D_v v = 1e5 N) and its yaw moment; the window and bound chosen on the suite's
      # current step against no detection in its moderate-sea station keeping; the spread
      # (600 s) keeps the rough sea's coloured innovations from setting it off in most
      # runs.  Off here (supply_vessel_dp.launch.py quick_bias:=true turns it on):
      # scenarios/bias_reset.yaml measures it (marine_dp_evaluate --suite).
      reset:
        enabled: false
        window: 60.0
        threshold: 20.0
        sigma: [100000.0, 100000.0, 2000000.0]
        position_sigma: 1.0
        velocity_sigma: 0.2
        spread_window: 600.0
        spread_gate: 5.0
    wave_drift:
      coefficients: [0.05, 0.2, 0.02]
    wind_model:
      coefficients: [0.7, 0.8, 0.1]
      frontal_area: 250.0
      lateral_area: 900.0
