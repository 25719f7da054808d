# What the feedforward a DP system has buys (docs/estimation.md, Feedforward): a suite for
# marine_dp_evaluate --suite, in suite.yaml's form.  The state estimator estimates the
# environment's wrench on the hull from its bias, an anemometer (vessel_sim sensors.wind.*,
# its wind_model.*) and a wave gauge (its drift model), and dp_controller takes what
# feedforward.* selects off its command (feedforward.enabled).  Each pair is a reference
# without feedforward and the same sea with it, every controller given the same.
#   marine_dp_evaluate --suite config/scenarios/feedforward.yaml --runs 10
scenarios:
  moderate_wave_gauge: &station
    description: 'The suite station_keeping_moderate_wave_gauge (no feedforward)'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
    duration: 300.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: &supply
      paper: {files: [controllers/supply_vessel.yaml]}
      backstepping: {files: [controllers/supply_vessel_backstepping.yaml]}
      pid: {files: [controllers/supply_vessel_pid.yaml]}
  moderate_wave_gauge_wind_ff:
    <<: *station
    description: 'The same with an anemometer, the wind model and its feedforward'
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true,
                   sensors.wind.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wind_model.enabled: true, feedforward.wind: true}
      dp_controller: {feedforward.enabled: true}
  moderate_wave_gauge_all_ff:
    <<: *station
    description: 'The same with the feedforward of the bias, the wind and the drift models'
    overrides:
      vessel_sim: {environment.sea_state: moderate, sensors.wave.enabled: true,
                   sensors.wind.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wind_model.enabled: true, feedforward.wind: true,
                        feedforward.bias: true, feedforward.wave_drift: true}
      dp_controller: {feedforward.enabled: true}
  rough_wave_gauge:
    <<: *station
    description: 'The suite station_keeping_rough_wave_gauge (no feedforward)'
    overrides:
      vessel_sim: {environment.sea_state: rough, sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: rough, wave_drift.enabled: true}
  rough_wave_gauge_wind_ff:
    <<: *station
    description: 'The rough sea with an anemometer, the wind model and its feedforward'
    overrides:
      vessel_sim: {environment.sea_state: rough, sensors.wave.enabled: true,
                   sensors.wind.enabled: true}
      state_estimator: {waves.sea_state: rough, wave_drift.enabled: true,
                        wind_model.enabled: true, feedforward.wind: true}
      dp_controller: {feedforward.enabled: true}
  current_step: &step
    <<: *station
    description: 'The suite current_step: at 150 s the 0.5 m/s current turns to the beam'
    overrides:
      vessel_sim: {environment.sea_state: moderate, current.step_time: 150.0,
                   current.step_speed: 0.5, current.step_direction: 1.5707963267948966}
      state_estimator: {waves.sea_state: moderate}
    step_time: 150.0
  current_step_bias_ff:
    <<: *step
    description: 'The current step with the feedforward of the bias estimate'
    overrides:
      vessel_sim: {environment.sea_state: moderate, current.step_time: 150.0,
                   current.step_speed: 0.5, current.step_direction: 1.5707963267948966}
      state_estimator: {waves.sea_state: moderate, feedforward.bias: true}
      dp_controller: {feedforward.enabled: true}
  # The moderate sea's wind and waves without its current (slack water): the suite's
  # current flows towards the bow against the wind and the waves, and their mean loads on
  # the hull nearly cancel (docs/estimation.md, Feedforward).
  slack_water_wave_gauge: &slack
    <<: *station
    description: 'The moderate wind and waves, no current (slack water), no feedforward'
    overrides:
      vessel_sim: {wind.speed: 12.0, wind.gust_sigma: 1.5, waves.hs: 3.0, waves.tp: 9.0,
                   waves.gamma: 3.3, sensors.wave.enabled: true}
      state_estimator: {waves.hs: 3.0, waves.tp: 9.0, wave_drift.enabled: true}
  slack_water_wave_gauge_wind_ff:
    <<: *slack
    description: 'Slack water with an anemometer, the wind model and its feedforward'
    overrides:
      vessel_sim: {wind.speed: 12.0, wind.gust_sigma: 1.5, waves.hs: 3.0, waves.tp: 9.0,
                   waves.gamma: 3.3, sensors.wave.enabled: true, sensors.wind.enabled: true}
      state_estimator: {waves.hs: 3.0, waves.tp: 9.0, wave_drift.enabled: true,
                        wind_model.enabled: true, feedforward.wind: true}
      dp_controller: {feedforward.enabled: true}
  beam_wind_wave_gauge: &beam
    <<: *station
    description: 'The moderate sea with its wind on the beam (from the east), no feedforward'
    overrides:
      vessel_sim: {environment.sea_state: moderate, wind.direction: 1.5707963267948966,
                   sensors.wave.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true}
  beam_wind_wave_gauge_wind_ff:
    <<: *beam
    description: 'The beam wind with an anemometer, the wind model and its feedforward'
    overrides:
      vessel_sim: {environment.sea_state: moderate, wind.direction: 1.5707963267948966,
                   sensors.wave.enabled: true, sensors.wind.enabled: true}
      state_estimator: {waves.sea_state: moderate, wave_drift.enabled: true,
                        wind_model.enabled: true, feedforward.wind: true}
      dp_controller: {feedforward.enabled: true}
