# Parameters of the arm_sim node, with their defaults: ros2 run arm_sim_node arm_sim_node --ros-args --params-file THIS
# Generated from arm_sim_node/parameters.py by scripts/gen_params.py: edit that file, not this one.
/**/arm_sim:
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
    # T, steps per episode [integer in [1, 1000000]; run time]
    steps: 60
    # σ² of the perturbation N(0, σ²·I) added to the motor output [≥ 0 and ≤ 100; run time]
    sigma2: 0.0
    # the perturbation applies for t > t₀ [integer in [-1, 1000000]; run time]
    t0: 10
    # seed of the perturbation (with the episode index) [integer in [0, 2147483647]; run time]
    seed: 0
    # 'white': a fresh draw N(0, σ²·I) every step t > t₀; 'offset': one draw held for every t > t₀ [one of white, offset; run time]
    perturbation: white
    # real-time pacing: ticks per second (0: as fast as the lockstep allows) [≥ 0 and ≤ 100000]
    rate: 0.0
    # dt: stamp increment per step (s), and the time the body runs per step; with rate = 1/dt the stamps follow the wall clock; body mujoco: a whole number of physics_step (refused at start otherwise); clock realtime: the letter's rate, each step's deadline [> 0 and ≤ 3600]
    step_period: 0.016666666666666666
    # clock realtime: the body's control rate (Hz): it steps its physics on the wall clock (physics_step) and publishes joint_states this often, and ticks each step at the first control tick at or after its stamp (a multiple of 1/step_period keeps them on time) [≥ 1 and ≤ 10000]
    control_rate: 200.0
    # seconds to wait for m*ₜ before aborting the episode [> 0 and ≤ 3600]
    timeout: 2.0
    # publish arm/pen_trace
    publish_markers: true
    # σ of the pen sensor's noise N(0, σ²·I) on arm/pen_measured (canvas units) [≥ 0 and ≤ 100; run time]
    sensor_sigma: 0.0
    # k: arm/pen_measured carries the reading of step t − k, published at step t (the controller's sensor_delay must be the same) [integer in [0, 1000]; run time]
    sensor_delay: 0
    # seed of the sensor noise (with the episode index) [integer in [0, 2147483647]; run time]
    sensor_seed: 0
    # arm link lengths (canvas units), one per joint; may change between episodes (a change of body) [run time]
    link_lengths: [6.0, 4.0, 2.0]
    # arm base position (x, y) in the canvas frame [2 numbers]
    base: [-6.0, -6.0]
    # joint angle offsets (rad): θⱼ = offsetⱼ + s·tanh(mⱼ)
    joint_offsets: [0.0, 1.5707963267948966, 0.0]
    # s in θⱼ = offsetⱼ + s·tanh(mⱼ) (rad) [> 0 and ≤ 10]
    joint_scale: 0.7853981633974483
    # what executes the commands: 'kinematic', the arm's kinematics (θ and the pen at once), or 'mujoco', the arm simulated by MuJoCo with position servos (lockstep: step_period of physics per step) [one of kinematic, mujoco]
    body: kinematic
    # MuJoCo body: a user's MJCF file (named hinge joints, a 'pen' site); '': generated from the arm's links
    mjcf: ''
    # MuJoCo body: servo stiffness kp (N·m/rad) [> 0 and ≤ 1e+06]
    kp: 100.0
    # MuJoCo body: servo damping kv (N·m·s/rad); 0: the default 2·√(0.1·kp) [≥ 0 and ≤ 1e+06]
    kv: 0.0
    # MuJoCo body: the physics step (s); the step period must be a whole number of them [> 0 and ≤ 1]
    physics_step: 0.001
