# The supply vessel (supply_vessel.yaml) on the four thrusters of supply.py of 2022: two
# bow tunnels (150 kN at x = 30, 22 m) and two main propellers (450.56 kN) whose yaw arms
# supply.py takes as -L/2 and +L/2 = 38.1 m: a simplified layout whose lever is its own,
# not the hull's (the beam is about 18 m), so it gives the controllers several times the
# yaw authority of the real hull.  Kept for runs that compare with that layout: give it
# after supply_vessel.yaml (thruster sections only).  Thrust K n |n| with K = 2.4 (tunnels)
# and 17.6 (mains) N/rpm^2 and n_max = 250 and 160 rpm; the rate limit f_max per second and
# the lag of 1 s as in supply_vessel.yaml.
vessel_sim:
  ros__parameters:
    # The same lists as thrust_allocator's below (no YAML anchors in ROS 2, ros2/rcl#563).
    thrusters:
      names: [bow_1, bow_2, main_starboard, main_port]
      kinds: [tunnel, tunnel, main, main]
      x: [30.0, 22.0, -30.0, -30.0]
      y: [0.0, 0.0, 38.1, -38.1]
      alpha: [1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      f_max: [150000.0, 150000.0, 450560.0, 450560.0]
      f_min: [-150000.0, -150000.0, -450560.0, -450560.0]
      rate: [150000.0, 150000.0, 450560.0, 450560.0]
      azimuth_rate: [0.0, 0.0, 0.0, 0.0]
      time_constant: [1.0, 1.0, 1.0, 1.0]

thrust_allocator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock
    thrusters:
      names: [bow_1, bow_2, main_starboard, main_port]
      kinds: [tunnel, tunnel, main, main]
      x: [30.0, 22.0, -30.0, -30.0]
      y: [0.0, 0.0, 38.1, -38.1]
      alpha: [1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      f_max: [150000.0, 150000.0, 450560.0, 450560.0]
      f_min: [-150000.0, -150000.0, -450560.0, -450560.0]
      rate: [150000.0, 150000.0, 450560.0, 450560.0]
      azimuth_rate: [0.0, 0.0, 0.0, 0.0]
      time_constant: [1.0, 1.0, 1.0, 1.0]
