# Section 5 of Kurtoglu et al., "Periodic disturbance estimation based adaptive robust
# control of marine vehicles": eq. (47), eq. (48), the listed gains, h = 5.
# A ROS 2 params file: each node reads its own section; the offline run reads them all.
vessel_sim:
  ros__parameters:
    mass_matrix: [1.0852, 0.0, 0.0, 0.0, 2.0575, -0.4087, 0.0, -0.4087, 0.2153]
    damping_matrix: [0.08656, 0.0, 0.0, 0.0, 0.0762, 0.1510, 0.0, 0.0151, 0.0031]
    initial_eta: [1.0, -1.0, 1.0]
    initial_yaw_unit: rad
    initial_nu: [0.0, 0.0, 0.0]
    disturbance:
      type: paper
    integration_step: 0.001
    step_period: 0.001

trajectory:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock (vessel_sim itself: false)
    reference:
      type: eq48
      amplitude: [10.0, 10.0, 5.0]
      frequency: 0.2
      phase: [0.0, 1.5707963267948966, 0.0]
      ramp_rate: 0.3
      yaw_unit: rad

dp_controller:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock (vessel_sim itself: false)
    k1: [7.25, 7.25, 8.0]
    k2: [6.0, 4.0, 4.5]
    gamma: [4.0, 5.0, 6.0, 4.0, 5.0, 7.0, 8.0, 5.0, 6.0]
    psi: [2.0, 4.0, 6.0]
    psi_l: [2.0, 4.0, 6.0]
    harmonics: 5
    theta0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    control_period: 0.001
    # Section 5's gains of the comparison controller (Du et al., 2018), used only with
    # controller.type du2018: OUR RECONSTRUCTION of that controller (core/du2018.py).
    du2018:
      k1: [27.0, 25.0, 22.0]
      k2: [15.0, 16.0, 14.0]
      g: [-1.205, -1.260, -1.315, -1.370, -1.425, -1.480, -1.535, -1.590, -1.645, -1.655,
          -1.710, -1.765]
      l: [2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0,
          0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0,
          0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0]
      q_alpha: [6.0e-4, 7.0e-4, 5.5e-4]
      q_kappa: [2.0e-4, 2.0e-4, 2.0e-4]
    discretisation:
      integration: forward_euler
      tau_uses: after_update
    # Not the paper's: the supervisor's limits for this vessel, above every value of the
    # nominal runs (peak |tau| 156 / 733 / 154, |theta_hat| 40, |W| 59 at h = 0).
    safety:
      max_wrench: [1000.0, 2000.0, 1000.0]
      max_tracking_error: [10.0, 10.0, 3.2]
      max_parameter_estimate: 100.0
      max_fourier_weight: 200.0

offline_run:
  ros__parameters:
    duration: 50.0
    control: continuous
    integration_step: 0.001
    l2_norm: integral
    harmonics_sweep: [0.0, 1.0, 3.0, 5.0]

# Not the paper's (it feeds back the exact state): the state_estimator's model is the
# paper's vessel above (the same M and D: a params file has no anchors, so they are
# written twice and a test keeps them equal), with no wave filtering (the paper's world
# has no waves) and a bias noise picked for its disturbance of about 1 N.  vessel_sim
# publishes odom itself unless publish_odom is false; then this node does.
state_estimator:
  ros__parameters:
    use_sim_time: true  # on vessel_sim's /clock (vessel_sim itself: false)
    control_period: 0.001
    model:
      mass_matrix: [1.0852, 0.0, 0.0, 0.0, 2.0575, -0.4087, 0.0, -0.4087, 0.2153]
      damping_matrix: [0.08656, 0.0, 0.0, 0.0, 0.0762, 0.1510, 0.0, 0.0151, 0.0031]
    bias:
      noise: [1.0, 1.0, 1.0]
