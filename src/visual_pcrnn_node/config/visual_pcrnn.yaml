# Parameters of the visual PC-RNN node (ros2 run visual_pcrnn_node visual_pcrnn_node --ros-args --params-file THIS)
/**/visual_pcrnn:
  ros__parameters:
    model: ""                 # empty: the shipped model that knows `letters`
    letters: ""               # e.g. abc, all: models/visual_abc.npz if all among a, b, c (or empty), else visual_all.npz
    mode: predict             # predict | infer | learn
    inference: hypotheses     # mode infer: hypotheses (calibrated, the default) | gradient (the paper's)
    alpha_h: 0.0              # motor→visual pathway gain (0: the visual model runs free)
    alpha_c: 0.0              # cause update rate (mode infer only)
    schedule: online          # learning schedule (mode learn): online | episode
    lr_out: 0.1
    lr_rec: 3.0
    target_source: controller # controller (visual/target) | teacher (visual/teacher)
    timeout: 2.0
    save_model: ""
    publish_markers: true
    run_id: ""                # empty: act on any start; pcaif graph run sets its run id
