# the nonlinear PID (the same K_p, K_i and K_d): written by marine_dp_tune, do not edit by hand.
# marine_dp_tune cybership2.yaml --period 8 8 5 --damping 1 --integral-ratio 0.1 --theta-rate 0.01 --control-period 0.01
# The method: docs/tuning.md.  Give it after the vessel file.
dp_controller:
  ros__parameters:
    adaptation:
      e_modification: 0.620282
      output_gain: [1.6789, 2.10561, 0.477273]
    control_period: 0.01
    controller: {type: pid}
    gamma: [40.3043, 40.3043, 10.948, 27.6, 7.2253, 8.8965, 40.3043, 0.338, 19.0]
    harmonics: 0
    k1: [0.248167, 0.259231, 0.382517]
    k2: [39.804, 52.2033, 5.03664]
    pid:
      integral_limit: [6.49631, 0.859512, 1.15641]
      kd: [39.804, 52.2033, 5.03664]
      ki: [1.24994, 1.63752, 0.547695]
      kp: [15.9147, 20.8495, 4.35842]
    psi: [1.0, 1.0, 1.0]
    psi_l: [1.0, 1.0, 1.0]
    safety:
      max_fourier_weight: 81.2
      max_parameter_estimate: 338.0
      max_tracking_error: [0.6275, 0.6275, 1.0]
      max_wrench: [8.12, 1.40747, 0.63336]
    theta0: [25.8, 33.8, 1.0948, 2.76, 0.72253, 0.88965, 7.25, -0.0313, 1.9]
