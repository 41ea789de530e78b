"""The demos and their pictures (scripts: they may import every layer; nothing in ``core``,
``loop`` or ``ros`` imports them): ``main`` (``lmpc-walking-demo``: the node walking the
simulated robot, ``ros_walk``; the core alone, ``--core``; a ``cmd_vel`` script through the
velocity planner, ``cmd_vel``) and ``plotting`` (the top view, the ZMP against its bounds)."""
