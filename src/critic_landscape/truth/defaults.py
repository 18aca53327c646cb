"""The truth's defaults, in a module of their own so that the command line reads them without
importing numba (docs/truth.md)."""

# The tolerance on the discount weight gamma^T of the first step not summed, and the most steps
# a rollout may run (a gamma whose horizon exceeds it is refused).
DEFAULT_TOL = 1e-8
DEFAULT_STEP_LIMIT = 100_000
# The central-difference step in actor-output units (torque_scale x h N m on the spacecraft):
# Q is smooth in u wherever the failure step does not move, its third derivative O(1), so the
# truncation error h^2/6 |d3Q/du3| ~ 1e-7 stays far above the rounding error eps Q / h ~ 1e-13.
DEFAULT_H = 1e-3
# The on-policy pool's default size and draw seed.
DEFAULT_POOL_SIZE = 2000
DEFAULT_POOL_SEED = 0
# The most replay-batch states of an off-policy snapshot (the truth of SB3's 256 x 256 actor
# costs ~13 rollouts of up to ~1800 control steps per state at gamma 0.99).
DEFAULT_OFFPOLICY_SAMPLES = 256
