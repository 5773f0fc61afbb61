# Parameters of the visual_pcrnn node, with their defaults: ros2 run visual_pcrnn_node visual_pcrnn_node --ros-args --params-file THIS
# Generated from visual_pcrnn_node/parameters.py by scripts/gen_params.py: edit that file, not this one.
/**/visual_pcrnn:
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
    # predict | infer (recognition: causes start uniform) | learn (local rules) [one of predict, infer, learn]
    mode: predict
    # mode 'infer': hypotheses (one clamped copy per letter, belief from their free energies, the model's calibrated α_h) | gradient (the paper's gradient descent on the causes with alpha_h, alpha_c) [one of hypotheses, gradient]
    inference: hypotheses
    # α_h: posterior gain of the hidden state towards the target (the motor→visual pathway gain; 0: the visual model runs free) [≥ 0 and ≤ 10; run time]
    alpha_h: 0.0
    # α_c: hidden-cause update rate (mode 'infer' only) [≥ 0 and ≤ 1000; run time]
    alpha_c: 0.0
    # λ_out, learning rate of W_out (mode 'learn') [≥ 0 and ≤ 100]
    lr_out: 0.1
    # λ_r, learning rate of W_p, W_f, W_c (mode 'learn') [≥ 0 and ≤ 1e+06]
    lr_rec: 3.0
    # controller: visual/target (oᵐ, motor→visual pathway); teacher: visual/teacher (a demonstration) [one of controller, teacher]
    target_source: controller
    # publish visual/prediction_marker
    publish_markers: true
