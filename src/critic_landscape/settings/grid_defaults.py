"""The loss grid's defaults, the one place the command line, the library and the tests read
them from (config.yaml and the workflow's JSON schema state the same values; a test holds them
equal). Plain numbers, so that reading them imports nothing."""

DEFAULT_RESOLUTION = 51
DEFAULT_MARGIN = 0.25
# Shared half-extent of the comparable landscapes in units of |w_centre| (docs/landscape.md,
# "Shared scale"): near the geometric mean (0.22) of the path-based PCA half-extents /
# |w_centre| of the default config's cart-pole runs (benchmarks/comparable_scales.py).
DEFAULT_SHARED_EXTENT = 0.25
