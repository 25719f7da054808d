# The nonlinear PID baseline for the supply vessel (vessels/supply_vessel.yaml), chosen
# here: K_p = omega^2 M_ii and K_d = 2 omega M_ii with omega = 0.1 rad/s (the same
# closed-loop bandwidth as controllers/supply_vessel.yaml's law), K_i = K_p omega / 10, the
# integral bounded so that K_i xi reaches 200 kN (x, y) and 5 MN m (yaw), about the mean
# environmental load of the rough sea.  Give it after controllers/supply_vessel.yaml (its
# control period and safety limits); theta0 is the feedforward's nominal model.
dp_controller:
  ros__parameters:
    controller:
      type: pid
    harmonics: 0
    pid:
      kp: [67644.0, 113412.0, 44523800.0]
      ki: [676.44, 1134.12, 445238.0]
      kd: [1352880.0, 2268240.0, 890476000.0]
      integral_limit: [300.0, 180.0, 11.0]
