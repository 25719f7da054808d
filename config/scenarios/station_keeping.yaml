# Station keeping of the supply vessel on its thrusters, through its sensors and the state
# estimator, at the origin: give it after paper.yaml, vessels/supply_vessel.yaml and a
# controller's file; the sea state comes from the suite (vessel_sim environment.sea_state
# and state_estimator waves.sea_state).
vessel_sim:
  ros__parameters:
    input: thrusters
    initial_eta: [0.0, 0.0, 0.0]
    step_period: 0.02
    integration_step: 0.02
    publish_odom: false
    sensors:
      enabled: true
      gnss:
        rate: 1.0
        sigma: 0.5
      compass:
        rate: 10.0
        sigma: 0.002
      gyro:
        enabled: true
        sigma: 0.0005
thrust_allocator:
  ros__parameters:
    allocation:
      period: 0.02
state_estimator:
  ros__parameters:
    control_period: 0.02
dp_controller:
  ros__parameters:
    actuation_feedback: true
trajectory:
  ros__parameters:
    reference:
      type: setpoint
