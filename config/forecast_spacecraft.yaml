# The landmark study's spacecraft family, C3 and C4 (docs/forecast_protocol.md, amendment 2):
# section 2's own split (training seeds 0-59, held-out seeds 60-209), in a config of its own, and
# without the truth and the closed loop, whose cost (about 14 CPU s a spacecraft run, B25) did
# not fit in the session beside the cart-pole family. The primary endpoint of C3 and C4 (the
# feature part's spectral abscissa of the TD update on the probe, episode 1) is measured; the
# truth candidates, the region-of-attraction share and the closed-loop radius are "not
# measured". Run it in a copy of its own (its tables replace the default run's):
#
#     snakemake -j2 forecast --configfile config/forecast_spacecraft.yaml
#
# Snakemake merges this file into config.yaml and replaces `systems` (see config/forecast.yaml).
systems:
  si2001_1Nm_scaled_fail:
    model: spacecraft
    critic_update: si2001
    torque_scale: 1.0
    input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    failure_reward: 1.0
  si2001_1Nm_scaled_nofail:
    model: spacecraft
    critic_update: si2001
    torque_scale: 1.0
    input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
seeds: [
  0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25,
  26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48,
  49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71,
  72, 73, 74, 75, 76, 77, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94,
  95, 96, 97, 98, 99, 100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114,
  115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133,
  134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150, 151, 152,
  153, 154, 155, 156, 157, 158, 159, 160, 161, 162, 163, 164, 165, 166, 167, 168, 169, 170, 171,
  172, 173, 174, 175, 176, 177, 178, 179, 180, 181, 182, 183, 184, 185, 186, 187, 188, 189, 190,
  191, 192, 193, 194, 195, 196, 197, 198, 199, 200, 201, 202, 203, 204, 205, 206, 207, 208, 209]
forecast:
  enabled: true
  training_seeds: [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
    25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47,
    48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59]
  protocol_ids: {si2001_1Nm_scaled_fail: C3, si2001_1Nm_scaled_nofail: C4}
  n_resamples: 2000
comparable:
  enabled: true
  batches: [probe]
  early_episodes: [1, 2, 3, 5, 8]
  uncertainty: {planes: 0, resamples: 0}
td_spectrum:
  enabled: true
  probe: true
  early_episodes: [1, 2, 3, 5, 8]
  pairs: []
truth: {enabled: false}
projections:
  random: {seed: 0}
snapshots: [final]
pd: {system: null}
evolution: {enabled: false}
framework: {enabled: false}
curvature: {enabled: false}
interactive: {enabled: false}
diagnosis: {enabled: false}
paper_match: {enabled: false}
stats: {n_resamples: 2000, n_permutations: 2000, seed: 0}
tables: {projection: random, episode: final}
