# What the quick bias buys and costs (docs/estimation.md, A load that steps): a suite for
# marine_dp_evaluate --suite, in suite.yaml's form.  The three tuned controllers of the
# supply vessel, each with the state estimator's bias.reset off (the suite's columns) and
# on: _reset the vessel file's window, threshold and sigma without the spread; _spread
# with the statistic normalised by the innovations' own spread too (the vessel file's
# bias.reset.spread_window); _ff with the bias estimate fed forward (feedforward.bias),
# alone and with the _spread detector; _r0025 the law and the PID tuned with a quarter of
# Fossen's integral ratio (controllers/integral_ratio/, docs/tuning.md), so that the
# observer's bias carries the integral.
#   marine_dp_evaluate --suite config/scenarios/bias_reset.yaml --runs 10 --workers 2
# What the columns override (anchors only: marine_dp_evaluate reads scenarios).
settings:
  plain: &plain {bias.reset.enabled: true, bias.reset.spread_window: 0.0}
  spread: &spread {bias.reset.enabled: true, bias.reset.spread_window: 600.0}
  ff: &ff {feedforward.bias: true}
  spread_ff: &spread_ff {bias.reset.enabled: true, bias.reset.spread_window: 600.0,
                         feedforward.bias: true}
  ff_on: &ff_on {feedforward.enabled: true}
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
    controllers: &reset
      paper: {files: [controllers/supply_vessel.yaml]}
      backstepping: {files: [controllers/supply_vessel_backstepping.yaml]}
      pid: {files: [controllers/supply_vessel_pid.yaml]}
      paper_reset: {files: [controllers/supply_vessel.yaml],
                    overrides: {state_estimator: *plain}}
      backstepping_reset: {files: [controllers/supply_vessel_backstepping.yaml],
                           overrides: {state_estimator: *plain}}
      pid_reset: {files: [controllers/supply_vessel_pid.yaml],
                  overrides: {state_estimator: *plain}}
      paper_spread:
        files: [controllers/supply_vessel.yaml]
        overrides: {state_estimator: *spread}
      paper_ff:
        files: [controllers/supply_vessel.yaml]
        overrides: {state_estimator: *ff, dp_controller: *ff_on}
      paper_spread_ff:
        files: [controllers/supply_vessel.yaml]
        overrides: {state_estimator: *spread_ff, dp_controller: *ff_on}
      backstepping_spread:
        files: [controllers/supply_vessel_backstepping.yaml]
        overrides: {state_estimator: *spread}
      backstepping_ff:
        files: [controllers/supply_vessel_backstepping.yaml]
        overrides: {state_estimator: *ff, dp_controller: *ff_on}
      backstepping_spread_ff:
        files: [controllers/supply_vessel_backstepping.yaml]
        overrides: {state_estimator: *spread_ff, dp_controller: *ff_on}
      pid_spread:
        files: [controllers/supply_vessel_pid.yaml]
        overrides: {state_estimator: *spread}
      pid_ff:
        files: [controllers/supply_vessel_pid.yaml]
        overrides: {state_estimator: *ff, dp_controller: *ff_on}
      pid_spread_ff:
        files: [controllers/supply_vessel_pid.yaml]
        overrides: {state_estimator: *spread_ff, dp_controller: *ff_on}
      paper_r0025:
        files: [controllers/integral_ratio/supply_vessel_r0025.yaml]
      pid_r0025:
        files: [controllers/integral_ratio/supply_vessel_r0025_pid.yaml]
      paper_r0025_spread_ff:
        files: [controllers/integral_ratio/supply_vessel_r0025.yaml]
        overrides: {state_estimator: *spread_ff, dp_controller: *ff_on}
      pid_r0025_spread_ff:
        files: [controllers/integral_ratio/supply_vessel_r0025_pid.yaml]
        overrides: {state_estimator: *spread_ff, dp_controller: *ff_on}
  station_keeping_rough:
    description: 'Station keeping in the rough sea'
    files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]
    overrides:
      vessel_sim: {environment.sea_state: rough}
      state_estimator: {waves.sea_state: rough}
    duration: 300.0
    score_from: 60.0
    pose_sigma: [1.0, 1.0, 0.02]
    controllers: *reset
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
    controllers: *reset
