"""The benchmarks, the soak and their timing helpers (scripts: they may import every layer;
nothing in ``core``, ``loop`` or ``ros`` imports them). One module per benchmark: ``main``
(``lmpc-walking-bench``) dispatches to ``solvers``, ``window``, ``intake``, ``settle``,
``capture_sweep`` and ``pushes`` (with its trials, ``push_trials``); ``node``
(``lmpc-walking-bench-node``, with ``cdr``: the encoders); ``feet``; ``soak``
(``lmpc-walking-soak``, its robot in ``follower``); ``machine_load`` and ``stall_watch``."""
