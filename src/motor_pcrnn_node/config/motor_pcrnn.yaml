# Parameters of the motor PC-RNN node
/**/motor_pcrnn:
  ros__parameters:
    model: ""                 # empty: the shipped model that knows `letters`
    letters: ""               # e.g. abc, all: models/motor_abc.npz if all among a, b, c (or empty), else motor_all.npz
    alpha_h: 0.0001           # posterior gain towards m*
    learn: false              # online learning from m* with the local rules
    schedule: online          # online | episode
    lr_out: 0.3
    lr_rec: 100.0
    timeout: 2.0
    save_model: ""
    run_id: ""                # empty: act on any start; pcaif graph run sets its run id
