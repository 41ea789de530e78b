# The plain LMPC of Dimitrov, Wieber, Ferreau and Diehl (ICRA 2008, Sec. II and III-A) with
# the HRP-2 values: constant 20 ms sampling (N = 75, 150 variables), one QP every 20 ms,
# solved by proxsuite, and the paper's objective (eq. 11) as printed: no terminal capture-point
# cost. It is the paper's baseline, for comparison and reproduction; hrp2.yaml is the default,
# fast and safer configuration (Sec. III, plus the terminal cost). Load with
#   ros2 run lmpc_walking_ros walking_pattern_generator --ros-args --params-file <this file>
/**:
  ros__parameters:
    # Linear inverted pendulum (eq. 1)
    com_height: 0.814          # h [m], HRP-2
    gravity: 9.81              # g [m/s^2]
    # Objective (eq. 11): jerk_weight |U|^2 + alpha |S_dot|^2 + beta |S - S_ref|^2
    jerk_weight: 1.0
    alpha: 10.0                # CoM velocity weight (paper: 10)
    beta: 2.0                  # CoM-to-reference weight (paper: 2)
    time_weighted: true        # weight each sample by T_k / T_1 (same integral for any sampling)
    # No terminal capture-point cost: eq. 11 as in the paper (hrp2.yaml ships one, see
    # docs/safety.md#terminal-capture-point-cost)
    capture_weight: 0.0        # [s]
    # Sole rectangle centred on each footstep pose; HRP-2 sole 0.2172 m x 0.138 m
    foot_length: 0.2172        # [m], along the sole's x axis
    foot_width: 0.138          # [m], along the sole's y axis
    zmp_margin: 0.0            # [m] the paper's constraints (eq. 5); config/hrp2.yaml ships 0.01
    # Support phases (assumption a4): T_s, T_d
    single_support_duration: 0.7   # [s] (used by the variable sampling pattern)
    double_support_duration: 0.1   # [s]
    # Preview window (Sec. III-A, III-E)
    preview_duration: 1.5      # T_p [s]
    sampling_period: 0.02      # T_k of the constant scheme, T_1 of every scheme [s]
    sampling_scheme: constant  # constant (N = 75) or variable (N = 32, Sec. III-E-2)
    variable_intervals: [0.02, 0.04, 0.06]   # allowed T_k of the variable scheme [s]
    variable_horizon: 32       # N of the variable scheme (paper: 32 samples, 64 variables)
    sub_intervals: 1           # no split of the first interval (Sec. III-E-1)

    # ---- the ROS node (walking_pattern_generator); the core ignores these keys ----
    # Loop (Sec. III-E-1): one QP every control period = sampling_period / sub_intervals
    # (20 ms), derived; a control_period key, if a file sets one, must equal it
    # QP backend: active-set (the paper's primal active-set, hot-started) or proxsuite
    solver: proxsuite
    solver_tolerance: 1.0e-9   # active-set: dual (relative); proxsuite: residual, duality gap
    solver_max_iterations: 1000
    time_budget: 0.0           # [s] per solve, 0 = the control period: active-set stops there with
                               # a feasible iterate; over budget -> WARN
    # State feedback: com_state closes the loop; none, or older than state_timeout -> open loop
    state_feedback: true
    state_timeout: 0.05        # [s]
    measured_acceleration: false # true: com_state's acceleration as it is; false: the model's
    # How much of com_state is trusted (docs/safety.md): a Kalman estimate of position and
    # velocity on the model; a departure beyond the gate is taken at once
    state_filter: true
    state_noise_position: 0.003      # [m] the estimator's (standard deviations)
    state_noise_velocity: 0.02       # [m/s]
    state_disturbance: 0.05          # [m/s^2] the robot's departure from the model
    state_gate: 5.0                  # [standard deviations]
    # Frames and names
    world_frame: world         # frame of footstep_plan, com_state and every output
    com_joint_name: com        # joint name in com_reference
    reference_preview_points: 8   # previewed points after point 0 in com_reference
    # A new plan must keep the footsteps on the ground where they are
    plan_position_tolerance: 0.01   # [m]
    plan_yaw_tolerance: 0.05        # [rad]
    # Lower-rate outputs
    visualization_rate: 5.0    # [Hz] preview/com_path, preview/zmp_path, support_polygons; 0 = off
    diagnostics_rate: 1.0      # [Hz] /diagnostics
    # Configure and activate at start; false under a lifecycle manager
    autostart: true
    # The feet: foot_references (both sole frames, point 0 and the previews of com_reference)
    # and support_state, every tick; a swing rises to step_height at mid-swing
    publish_feet: true
    step_height: 0.05          # [m]
    left_foot_frame: left_foot
    right_foot_frame: right_foot
