# The landmark study's cart-pole family, C1 and C2 (docs/forecast_protocol.md; docs/results.md
# R20): config/forecast.yaml with its systems cut to the two cart-pole readings. Run it in a copy
# of its own (its tables replace the default run's):
#
#     snakemake -j2 forecast --configfile config/forecast_cartpole.yaml
#
# Snakemake merges this file into config.yaml and replaces `systems` (see config/forecast.yaml).
systems:
  cartpole:
    model: cartpole
  cartpole_literal:
    model: cartpole
    critic_update: si2001

# Section 2: seeds 0-299, training 0-99.
seeds: [
  0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25,
  26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49,
  50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73,
  74, 75, 76, 77, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94, 95, 96, 97,
  98, 99, 100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116,
  117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135,
  136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150, 151, 152, 153, 154,
  155, 156, 157, 158, 159, 160, 161, 162, 163, 164, 165, 166, 167, 168, 169, 170, 171, 172, 173,
  174, 175, 176, 177, 178, 179, 180, 181, 182, 183, 184, 185, 186, 187, 188, 189, 190, 191, 192,
  193, 194, 195, 196, 197, 198, 199, 200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211,
  212, 213, 214, 215, 216, 217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230,
  231, 232, 233, 234, 235, 236, 237, 238, 239, 240, 241, 242, 243, 244, 245, 246, 247, 248, 249,
  250, 251, 252, 253, 254, 255, 256, 257, 258, 259, 260, 261, 262, 263, 264, 265, 266, 267, 268,
  269, 270, 271, 272, 273, 274, 275, 276, 277, 278, 279, 280, 281, 282, 283, 284, 285, 286, 287,
  288, 289, 290, 291, 292, 293, 294, 295, 296, 297, 298, 299]

forecast:
  enabled: true
  training_seeds: [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25,
    26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48,
    49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71,
    72, 73, 74, 75, 76, 77, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94,
    95, 96, 97, 98, 99]
  protocol_ids:
    cartpole: C1
    cartpole_literal: C2
  n_resamples: 2000

# Section 3: the landmarks. The truth, the closed loop, the probe landscapes and the TD
# spectrum are measured at these episode ends.
comparable:
  enabled: true
  batches: [probe]
  early_episodes: [1, 2, 3, 5, 8]
  # the plane interval and batch bootstrap are no candidates: not computed
  uncertainty: {planes: 0, resamples: 0}
td_spectrum:
  enabled: true
  probe: true
  early_episodes: [1, 2, 3, 5, 8]
  pairs: []
# the on-policy pool (section 5: the truth candidates are on it)
truth:
  enabled: true
  batches: [onpolicy]
  starts: 100
  pool_size: 500

# The random plane only: the comparable PCA plane is fitted to the whole path (section 5's
# amendment), and the final snapshot only, which every run needs for its evaluation tables.
projections:
  random:
    seed: 0
snapshots: [final]

# Steps the study does not read.
pd:
  system: null
evolution:
  enabled: false
framework:
  enabled: false
curvature:
  enabled: false
interactive:
  enabled: false
diagnosis:
  enabled: false
paper_match:
  enabled: false
stats:
  n_resamples: 2000
  n_permutations: 2000
  seed: 0
tables:
  projection: random
  episode: final
