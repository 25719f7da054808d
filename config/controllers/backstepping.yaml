# The paper's backstepping law without adaptation (dp_controller controller.type
# backstepping): theta_hat held at theta0 (the nominal model: give the vessel's; the suite
# does with nominal_model: vessel), no Fourier terms.  Give it after the law's file of the
# vessel (paper.yaml, controllers/supply_vessel.yaml): the same K1, K2.
dp_controller:
  ros__parameters:
    controller:
      type: backstepping
    harmonics: 0
