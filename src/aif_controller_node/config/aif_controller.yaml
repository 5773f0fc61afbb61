# Parameters of the aif_controller node, with their defaults: ros2 run aif_controller_node aif_controller_node --ros-args --params-file THIS
# Generated from aif_controller_node/parameters.py by scripts/gen_params.py: edit that file, not this one.
/**/aif_controller:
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
    # α_m: gain of the visual→motor pathway, gradient step on ‖f(m) − T(oᵛ)‖² per trajectory (0: no control) [≥ 0 and ≤ 100; run time]
    alpha_m: 0.041666666666666664
    # intermittent control: correct only where ‖e‖²/2 > threshold [≥ 0 and ≤ 1e+06; run time]
    threshold: 0.0
    # gradient steps per time step [integer in [1, 1000]; run time]
    iterations: 1
    # s: scaling of the visual prediction about (0, 0) [> 0 and ≤ 100; run time]
    scale: 1.0
    # θ: rotation of the visual prediction about (0, 0) (rad) [≥ -3.14159 and ≤ 3.14159; run time]
    rotation: 0.0
    # how the two pathways are weighted: 'fixed' (the gains as given) or 'precision' (both on, each correction scaled by the trust its learned precisions give it) [one of fixed, precision; run time]
    weighting: fixed
    # τ: memory of the precision estimator in steps (γ = 1 − 1/τ) [≥ 1 and ≤ 1e+06; run time]
    precision_tau: 10.0
    # Σ₀: prior variance of every error component of the precision estimator (pen units²) [> 0 and ≤ 1e+06; run time]
    precision_prior_variance: 0.196
    # ν₀: weight of the precision prior in pseudo-observations [> 0 and ≤ 1e+06; run time]
    precision_prior_weight: 1.0
    # seconds to wait for the missing inputs of a step before reporting them [> 0 and ≤ 3600]
    timeout: 1.5
    # the controller's f: 'analytic', the arm's kinematics (link_lengths, ...); 'learned', the network of forward_model_file, adapting online from arm/pen; 'dynamics', the kinematics through the body's learned dynamics of forward_model_file, from the latest joint_states [one of analytic, learned, dynamics]
    forward_model: analytic
    # forward_model = learned: the learned forward model file (.npz, `pcaif babble`); dynamics: the body dynamics file (.npz, `pcaif babble-body`)
    forward_model_file: ''
    # forward_model = dynamics, clock realtime: predict through the file's model for every latency (pcaif babble-body --latency-aware), from the joints' effort and the time since the state's stamp
    latency_compensation: false
    # latency_compensation: seconds from the start of a step's control to its command reaching the body (added to the time since the state's stamp) [≥ 0 and ≤ 1]
    latency_margin: 0.001
    # online learning rate of the learned f̂ from arm/pen (0: frozen) [≥ 0 and ≤ 10; run time]
    forward_lr: 0.01
    # the sensory error: 'forward_model', f(m̃) − T(oᵛ) (the paper's); 'measured', the latest reading of arm/pen_measured in place of f(m̃) [one of forward_model, measured]
    sensory_source: forward_model
    # sensory_source measured: f(m̃ₜ) + (yₛ − f(uₛ)) in place of yₛ, the delay compensated through the forward model
    delay_compensation: false
    # k: the error of step t uses the reading of step t − 1 − k (the arm's sensor_delay) [integer in [0, 1000]]
    sensor_delay: 0
    # arm link lengths (canvas units), one per joint
    link_lengths: [6.0, 4.0, 2.0]
    # arm base position (x, y) in the canvas frame [2 numbers]
    base: [-6.0, -6.0]
    # joint angle offsets (rad): θⱼ = offsetⱼ + s·tanh(mⱼ)
    joint_offsets: [0.0, 1.5707963267948966, 0.0]
    # s in θⱼ = offsetⱼ + s·tanh(mⱼ) (rad) [> 0 and ≤ 10]
    joint_scale: 0.7853981633974483
