# How the state estimator's wave drift model (docs/estimation.md) fares when what it is told
# is wrong: a suite for marine_dp_evaluate --suite, in suite.yaml's form.  Every scenario
# is the suite's moderate-sea station keeping (the supply vessel, Hs 3 m from the north,
# head-on) with a wave gauge (vessel_sim sensors.wave.*) and the drift model on, but one
# thing changed; the first two are the references without and with the model (and the
# short-crested and the beam sea have theirs).
#   marine_dp_evaluate --suite config/scenarios/wave_drift_model.yaml --controllers paper --runs 10
# (docs/estimation.md gives that run's footprints).
scenarios:
  without_the_model: &station
    description: 'No wave gauge, no drift model (the suite station_keeping_moderate)'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: moderate}
      state_estimator: {waves.sea_state: moderate}
    duration: 300.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: &supply
      paper: {files: [controllers/supply_vessel.yaml]}
      backstepping: {files: [controllers/supply_vessel_backstepping.yaml]}
      pid: {files: [controllers/supply_vessel_pid.yaml]}
  with_the_model:
    <<: *station
    description: "The gauge and the model with the simulator's drift coefficients"
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
  coefficients_30_percent_low:
    <<: *station
    description: "The model's drift coefficients 0.7 of the hull's"
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wave_drift.coefficients: [0.035, 0.14, 0.014]}
  coefficients_30_percent_high:
    <<: *station
    description: "The model's drift coefficients 1.3 of the hull's"
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wave_drift.coefficients: [0.065, 0.26, 0.026]}
  direction_20_degrees_off:
    <<: *station
    description: 'The waves from the north, the model told 20 degrees east of it'
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wave_drift.direction: 0.349}
  spread_sea_without_the_model:
    <<: *station
    description: 'A short-crested sea (cos^2s, s = 4): no gauge, no model'
    overrides:
      vessel_sim: {environment.sea_state: moderate, waves.spreading: 4.0}
      state_estimator: {waves.sea_state: moderate}
  spread_sea:
    <<: *station
    description: 'A short-crested sea (cos^2s, s = 4); the model takes it long-crested'
    overrides:
      vessel_sim: {environment.sea_state: moderate, waves.spreading: 4.0,
                   sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
  gauge_noise_0_2_m:
    <<: *station
    description: 'A wave gauge of 0.2 m noise (0.05 m in the others)'
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true,
                   sensors.wave.sigma: 0.2}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
  gauge_at_1_hz_0_5_s_late:
    <<: *station
    description: 'A wave gauge at 1 Hz (2 Hz in the others), 0.5 s late'
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true,
                   sensors.wave.rate: 1.0, sensors.wave.latency: 0.5}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
  beam_sea_without_the_model:
    <<: *station
    description: 'The waves from the east, beam-on: no gauge, no model'
    overrides:
      vessel_sim: {environment.sea_state: moderate, waves.direction: 1.5708}
      state_estimator: {waves.sea_state: moderate}
  beam_sea_with_the_model:
    <<: *station
    description: 'The waves from the east, beam-on, with the gauge and the model'
    overrides:
      vessel_sim: {environment.sea_state: moderate, waves.direction: 1.5708,
                   sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wave_drift.direction: 1.5708}
