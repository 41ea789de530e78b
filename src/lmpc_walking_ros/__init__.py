"""Online walking pattern generation with linear MPC (Dimitrov et al., ICRA 2008)."""

__version__ = '0.1.0'
