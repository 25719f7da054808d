# The nonlinear PID baseline (dp_controller controller.type pid) for the paper's vessel:
# gains chosen here, not the paper's.  K_p and K_d are the PD the paper's law is near the
# body velocity (K_p = K2 K1 + 1 from J^T z1, K_d = K2 with paper.yaml's K1, K2), K_i
# about a tenth of K_p per second; the integral bound lets K_i xi reach 5 N (N m).  The
# feedforward's nominal model is theta0: give the vessel's (the suite does, from the
# vessel's M and D: controllers.<name>.nominal_model: vessel).
dp_controller:
  ros__parameters:
    controller:
      type: pid
    harmonics: 0
    pid:
      kp: [44.5, 30.0, 37.0]
      ki: [5.0, 5.0, 5.0]
      kd: [6.0, 4.0, 4.5]
      integral_limit: [1.0, 1.0, 1.0]
