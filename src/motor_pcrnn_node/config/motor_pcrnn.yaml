# Parameters of the motor_pcrnn node, with their defaults: ros2 run motor_pcrnn_node motor_pcrnn_node --ros-args --params-file THIS
# Generated from motor_pcrnn_node/parameters.py by scripts/gen_params.py: edit that file, not this one.
/**/motor_pcrnn:
  ros__parameters:
    # the run this node belongs to: it acts only on episode/start and episode/begin messages carrying this id (set by pcaif graph run); empty: accept any
    run_id: ''
    # serve the parameter services (ros2 param, pcaif graph experiment's run-time changes); false saves their share of each step's CPU (scripts/bench_graph.py --no-param-services)
    parameter_services: true
    # rclpy's default QoS-event handlers on every publisher and subscription (each is one more waitable per wake-up); false: only the incompatible-QoS warning of the subscriptions
    publisher_events: false
    # lockstep: every step waits for its inputs (exact parity with the core); realtime: the steps follow the wall clock at the arm's step_period, the body never waits, a step whose inputs come after its deadline (the next step's stamp) is missed: counted, on /diagnostics, the body holds its last command (all four nodes alike) [one of lockstep, realtime]
    clock: lockstep
    # clock realtime: SCHED_FIFO priority (1-99) of every thread of the node's process, as ros2_control's controller_manager runs its loop (the same default); 0: the OS's default scheduler. When the OS refuses (no CAP_SYS_NICE, ulimit -r), the node warns naming what failed and runs on (pcaif_ros/realtime_scheduling.py) [integer in [0, 99]]
    thread_priority: 50
    # clock realtime: lock the process's memory in RAM (mlockall), so that no step waits for a page fault; refused by the OS: a warning
    lock_memory: false
    # the CPUs the node's process may run on, comma-separated ('1', '0,1'), in both clocks; empty: all it has (pcaif graph run fills it in the lockstep: --cpu-affinity); refused by the OS: a warning
    cpu_affinity: ''
    # write the cProfile of the node's spin to PROFILE_DIR/<node>.prof on shutdown (scripts/bench_graph.py --profile); empty: no profile
    profile_dir: ''
    # model file (.npz); empty: the shipped model that knows `letters` [run time]
    model: ''
    # letters this node must know ('abc', 'a,d,z', 'all'); with an empty `model`: the shipped abc model when they are all among a, b, c (or none is given), else the 20-letter one
    letters: ''
    # learning schedule in mode 'learn': online (every step) or episode [one of online, episode]
    schedule: online
    # seconds to wait for a step's target before aborting the episode [> 0 and ≤ 3600]
    timeout: 2.0
    # write the learned model here on shutdown (mode 'learn')
    save_model: ''
    # predict | learn (online from the targets m* with the local rules) [one of predict, learn]
    mode: predict
    # α_h: posterior gain of the hidden state towards m* [≥ 0 and ≤ 10; run time]
    alpha_h: 0.0001
    # λ_out, learning rate of W_out (mode 'learn') [≥ 0 and ≤ 100]
    lr_out: 0.3
    # λ_r, learning rate of W_p, W_f, W_c (mode 'learn') [≥ 0 and ≤ 1e+06]
    lr_rec: 100.0
