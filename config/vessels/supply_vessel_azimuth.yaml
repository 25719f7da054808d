# The supply vessel (supply_vessel.yaml) driven by two azimuth thrusters aft instead of its
# two fixed main propellers, with supply.py's two bow tunnels: the common DP layout of a
# platform supply vessel.  Thruster sections only: give it after supply_vessel.yaml (a
# later --params-file replaces an earlier one's values; Scenario.from_file([...]) does the
# same).
#
# Estimates (no published data for this hull; say so when you use them): the azimuths
# 33 m aft of the origin and 5 m to each side (the hull is 76.2 m long and about 18.8 m
# wide), 450.56 kN each (supply.py's main propeller), a thrust rate of f_max per second and
# a first-order lag of 1 s as the other thrusters, and an azimuth rate of 0.2 rad/s (about
# 2 rpm, the order of DP azimuth slew rates).  An azimuth's angle is its own allocation
# variable: it turns towards the wrench within its azimuth rate, its thrust inside the
# 16-gon of its circular limit (see README, Thrusters and allocation).
vessel_sim:
  ros__parameters:
    # The same lists as thrust_allocator's below (no YAML anchors in ROS 2, ros2/rcl#563).
    thrusters:
      names: [bow_1, bow_2, azimuth_port, azimuth_starboard]
      kinds: [tunnel, tunnel, azimuth, azimuth]
      x: [30.0, 22.0, -33.0, -33.0]
      y: [0.0, 0.0, -5.0, 5.0]
      alpha: [1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      f_max: [150000.0, 150000.0, 450560.0, 450560.0]
      f_min: [-150000.0, -150000.0, 0.0, 0.0]
      rate: [150000.0, 150000.0, 450560.0, 450560.0]
      azimuth_rate: [0.0, 0.0, 0.2, 0.2]
      time_constant: [1.0, 1.0, 1.0, 1.0]

thrust_allocator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock
    thrusters:
      names: [bow_1, bow_2, azimuth_port, azimuth_starboard]
      kinds: [tunnel, tunnel, azimuth, azimuth]
      x: [30.0, 22.0, -33.0, -33.0]
      y: [0.0, 0.0, -5.0, 5.0]
      alpha: [1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      f_max: [150000.0, 150000.0, 450560.0, 450560.0]
      f_min: [-150000.0, -150000.0, 0.0, 0.0]
      rate: [150000.0, 150000.0, 450560.0, 450560.0]
      azimuth_rate: [0.0, 0.0, 0.2, 0.2]
      time_constant: [1.0, 1.0, 1.0, 1.0]
