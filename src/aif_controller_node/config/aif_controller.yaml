# Parameters of the active-inference controller node
/**/aif_controller:
  ros__parameters:
    alpha_m: 0.041666666666666664   # visual→motor gain per trajectory (the notebook's 5/(2·60))
    threshold: 0.0                  # intermittent control on ‖e‖²/2 (0: always)
    iterations: 1
    scale: 1.0                      # scaling of the visual prediction
    rotation: 0.0                   # rotation of the visual prediction (rad)
    weighting: fixed                # 'fixed' gains or 'precision' (both pathways scaled by their trust)
    precision_tau: 10.0             # precision estimator: memory in steps
    precision_prior_variance: 0.196 # its prior variance Σ₀ (pen units²)
    precision_prior_weight: 1.0     # its prior's weight ν₀ (pseudo-observations)
    timeout: 1.5
    forward_model: "analytic"       # the controller's f: analytic (the arm below) or learned (forward_model_file)
    forward_model_file: ""          # learned forward model (.npz, pcaif babble), e.g. models/forward_arm.npz
    forward_lr: 0.01                # online learning rate of the learned f̂ from arm/pen (0: frozen)
    sensory_source: "forward_model" # the sensory error: forward_model, f(m̃) − T(oᵛ); measured, arm/pen_measured
    delay_compensation: false       # measured: f(m̃ₜ) + (yₛ − f(uₛ)), the delay compensated through the forward model
    sensor_delay: 0                 # k: step t uses the reading of step t − 1 − k (the arm's sensor_delay)
    link_lengths: [6.0, 4.0, 2.0]
    base: [-6.0, -6.0]
    joint_offsets: [0.0, 1.5707963267948966, 0.0]
    joint_scale: 0.7853981633974483
    run_id: ""                # empty: act on any start; pcaif graph run sets its run id
