# The screen of docs/forecast_protocol.md section 1 for C5: seeds 1000-1019 of each ADHDP
# variant of config/variants.yaml, trained and evaluated and nothing else. A variant enters the
# study if its rarer outcome (diverged, or the frozen final policy failed its evaluation) has at
# least 4 of the 20. Run it in a copy of its own, then read the screen:
#
#     snakemake -j2 results/evaluation/{spacecraft,spacecraft_literal,spacecraft_td0,\
#       spacecraft_literal_target,spacecraft_literal_clip,spacecraft_decay}/seed{1000..1019}.json \
#       --configfile config/forecast_screen.yaml
#     python -m critic_landscape.analysis.screen results/evaluation
#
# Snakemake merges this file into config.yaml and replaces `systems` (see config/forecast.yaml).
systems:
  spacecraft:
    model: spacecraft
  spacecraft_literal:
    model: spacecraft
    critic_update: si2001
  spacecraft_td0:
    model: spacecraft
    critic_update: td0
  spacecraft_literal_target:
    model: spacecraft
    critic_update: si2001
    target_critic_tau: 0.01
  spacecraft_literal_clip:
    model: spacecraft
    critic_update: si2001
    critic_grad_clip: 1.0
  spacecraft_decay:
    model: spacecraft
    critic_weight_decay: 0.001
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017, 1018, 1019]
