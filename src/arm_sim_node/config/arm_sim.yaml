# Parameters of the arm simulator node
/**/arm_sim:
  ros__parameters:
    steps: 60                       # T, steps per episode
    sigma2: 0.0                     # perturbation variance (the paper: 0 .. 1.0)
    t0: 10                          # perturbation for t > t0
    perturbation: white             # white: a fresh draw every step; offset: one draw held for t > t0
    seed: 0
    rate: 0.0                       # real-time pacing in Hz (0: as fast as the lockstep allows)
    step_period: 0.016666666666666666
    timeout: 2.0
    publish_markers: true
    sensor_sigma: 0.0               # σ of the pen sensor's noise on arm/pen_measured (canvas units)
    sensor_delay: 0                 # k: arm/pen_measured carries the reading of step t − k
    sensor_seed: 0                  # seed of the sensor noise (with the episode index)
    link_lengths: [6.0, 4.0, 2.0]   # the body: may change between episodes
    base: [-6.0, -6.0]
    joint_offsets: [0.0, 1.5707963267948966, 0.0]
    joint_scale: 0.7853981633974483
    run_id: ""                # empty: act on any start; pcaif graph run sets its run id
