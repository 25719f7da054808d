# What the integral action costs and buys (docs/tuning.md, The integral's price): a suite for
# marine_dp_evaluate --suite, in suite.yaml's form.  The paper's law and the PID tuned by one
# method (marine_dp_tune --period 60) at three integral ratios, K_i = r omega K_p: 0.1 (the
# suite's files, Fossen's ratio), 0.05 and 0.025 (controllers/integral_ratio/, written by
# marine_dp_tune ... --integral-ratio R --name supply_vessel_rR), beside the law without
# integral action; three scenarios of the suite.
#   marine_dp_evaluate --suite config/scenarios/integral_ratio.yaml --runs 10 --workers 2
scenarios:
  station_keeping_moderate:
    description: 'The supply vessel holding the origin on thrusters, sensors and observer'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: moderate}
      state_estimator: {waves.sea_state: moderate}
    duration: 300.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: &ratios
      backstepping: {files: [controllers/supply_vessel_backstepping.yaml]}
      paper_r10: {files: [controllers/supply_vessel.yaml]}
      paper_r05: {files: [controllers/integral_ratio/supply_vessel_r005.yaml]}
      paper_r025: {files: [controllers/integral_ratio/supply_vessel_r0025.yaml]}
      pid_r10: {files: [controllers/supply_vessel_pid.yaml]}
      pid_r05: {files: [controllers/integral_ratio/supply_vessel_r005_pid.yaml]}
      pid_r025: {files: [controllers/integral_ratio/supply_vessel_r0025_pid.yaml]}
  station_keeping_moderate_wave_gauge:
    description: 'Station keeping in the moderate sea with a wave gauge and the drift model'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {wave_drift.enabled: true, waves.sea_state: moderate}
    duration: 300.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: *ratios
  current_step:
    description: 'Station keeping in the moderate sea; at 150 s its 0.5 m/s current turns from the bow to the beam'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: moderate, current.step_time: 150.0,
                   current.step_speed: 0.5, current.step_direction: 1.5707963267948966}
      state_estimator: {waves.sea_state: moderate}
    duration: 300.0
    step_time: 150.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: *ratios
