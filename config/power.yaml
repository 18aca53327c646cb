# Seeds enough to answer "does an index tell converged from failed runs?" (docs/statistics.md,
# "Power"). Run it over config.yaml with
#
#     snakemake -j2 all --configfile config/power.yaml
#
# Snakemake merges this file into config.yaml key by key; only `systems` is replaced instead
# (the Snakefile does that for any command-line config naming systems), so the spacecraft
# systems of config.yaml do not run. Every key not set here keeps config.yaml's value.
#
# Its outputs go to results/ like the default run's: the runs, landscapes and indices of seeds
# 0-9 are the default's (same settings, so Snakemake reuses them), but the tables, statistics
# and figures are replaced by this run's. Run it in a separate copy to keep both.

# The cart-pole systems in both readings of the critic update. The spacecraft has no
# converged run in either reading (10 / 10 fail), so no within-system test is possible there
# and more seeds would not change that.
systems:
  cartpole:
    model: cartpole
  cartpole_literal:
    model: cartpole
    critic_update: si2001

# 81 seeds (0-80). An AUROC of 0.8 needs 27 runs of each outcome for 80 % power at the Holm
# threshold of the smallest p, 0.05 / 32 (critic_landscape.diagnosis.separation.runs_needed; 32 tests =
# 2 systems x 2 projections x 2 snapshots x 4 indices, the same family as config.yaml's, whose
# spacecraft systems have no test). At the measured convergence rates (cartpole 6 / 10,
# cartpole_literal 4 / 10: the rarer outcome 0.4 in both), 81 is the smallest N for which
# both outcomes of a system reach 27 runs with probability >= 0.9 (seeds_needed(27, 0.4)).
# Seeds 0-9 are the default config's.
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23,
  24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46,
  47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69,
  70, 71, 72, 73, 74, 75, 76, 77, 78, 79, 80]

# The planes and snapshots of config.yaml, so the family of tests is the one the power is
# computed for.
projections:
  pca: {}
  random:
    seed: 0
snapshots: [final, mid]

# Grids stay at config.yaml's 51 x 51: the indices (sharpness on a circle of 0.1 h, the fit
# within 0.2 h) depend on the resolution, and a coarser grid would test other numbers than the
# default run reports; it would save little, as a 51 x 51 grid takes 36-55 ms and a job's
# Python start about 2-3 s.

# No spacecraft system, so no PD baseline.
pd:
  system: null

# The 100 000-permutation floor 2e-5 and Monte Carlo error (about 1.3e-4 at p = 0.0016) are
# well below the Holm threshold 0.05 / 32 = 0.0016; with 10 000 the error would be about 4e-4.
stats:
  n_resamples: 10000
  n_permutations: 100000
  seed: 0

# The expensive optional steps are not needed for the question.
evolution:
  enabled: false
curvature:
  enabled: false
interactive:
  enabled: false

# The diagnosis (docs/statistics.md, "The diagnosis"): its family is every index x batch x plane
# x snapshot, larger than the AUROC table's, so its Holm threshold is smaller; 100 000
# permutations keep the randomized p's floor (2e-5) well below it. The settings sweep uses the
# first 20 seeds (diagnosis.settings_sweep.max_seeds of config.yaml), bounding its cost.
diagnosis:
  n_resamples: 10000
  n_permutations: 100000
  seed: 0
  settings_sweep:
    enabled: true

# The prospective test's early snapshots, chosen from the default config's first successes
# (seeds 0-9, both readings) before this run, so that the test stays prospective.
comparable:
  early_episodes: [1, 4, 11]

# Not needed for the question, and each would add minutes to this 162-run sweep: the TD spectrum
# (its early warning is measured by benchmarks/td_spectrum_validation.py, docs/td_spectrum.md) and
# the framework's per-representative figures.
td_spectrum:
  enabled: false
framework:
  enabled: false
