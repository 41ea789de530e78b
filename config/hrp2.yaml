# Default parameters of lmpc_walking_ros: HRP-2 values from Dimitrov, Wieber, Ferreau and
# Diehl, "On the Implementation of Model Predictive Control for On-line Walking Pattern
# Generation", ICRA 2008 (Sec. III-A, III-E). Load with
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
    # Sole rectangle centred on each footstep pose; HRP-2 sole 0.2172 m x 0.138 m
    foot_length: 0.2172        # [m], along the sole's x axis
    foot_width: 0.138          # [m], along the sole's y axis
    # Support phases (assumption a4): T_s, T_d
    single_support_duration: 0.7   # [s] (used by the variable sampling pattern)
    double_support_duration: 0.1   # [s]
    # Preview window (Sec. III-A, III-E)
    preview_duration: 1.5      # T_p [s]
    sampling_period: 0.02      # T_k of the constant scheme, T_1 of every scheme [s]
    sampling_scheme: constant  # constant (N = 75) or variable (Sec. III-E-2)
    variable_intervals: [0.02, 0.04, 0.06]   # allowed T_k of the variable scheme [s]
    variable_horizon: 32       # N of the variable scheme (paper: 32 samples, 64 variables)
    sub_intervals: 1           # split of the first interval (Sec. III-E-1)
