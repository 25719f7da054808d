# The paper's law (dp_controller) tuned for the supply vessel (vessels/supply_vessel.yaml):
# gains chosen here, not the paper's (its gains are for its own 1 kg-scale vessel and give
# this 6000 t vessel a few newtons).  Give it after paper.yaml and the vessel file.
#
# K2 = 2 omega M_ii and K1 = omega / 2 with omega = 0.1 rad/s: near the body velocity the
# law is a PD with K_p = K2 K1 = omega^2 M_ii and K_d = 2 omega M_ii, a critically damped
# closed loop of about 60 s period, usual for DP.  The adaptation is slow (gamma, psi 1):
# theta_hat starts at 0 as in the paper and the law runs mostly on its fixed part; h = 0.
# The supervisor's limits are this vessel's: about the thrust of supply.py's thrusters.
dp_controller:
  ros__parameters:
    k1: [0.05, 0.05, 0.05]
    k2: [1352880.0, 2268240.0, 890476000.0]
    gamma: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    psi: [1.0, 1.0, 1000.0]
    psi_l: [1.0, 1.0, 1000.0]
    harmonics: 0
    control_period: 0.02
    safety:
      max_wrench: [1000000.0, 1000000.0, 50000000.0]
      max_tracking_error: [50.0, 50.0, 3.0]
      max_parameter_estimate: 1000000000000.0
      max_fourier_weight: 1000000000000.0
