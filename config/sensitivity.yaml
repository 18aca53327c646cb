# Which unstated choices make the paper's spacecraft? (docs/training.md, "Which unstated
# choices make the paper's spacecraft?"). The appendix's literal critic update (si2001) on the
# spacecraft over the choices the paper does not state: the torque scale (1, 0.1, 0.02 N m), the
# network input scaling (raw: unscaled, the default; scaled: every state divided by 0.1, so the
# O(0.1) states reach the networks at O(1)) and a failure signal (nofail: the stage cost at the
# state limit, at most 0.06, the default; fail: r = 1 at a state-limit step, the spacecraft's r
# being a cost), 10 seeds each; residual and td0 at the paper's torque, unscaled, with and
# without the failure signal, for contrast. Run it in a separate copy of the repository (its
# tables and figures replace the default run's) with
#
#     snakemake -j2 all --configfile config/sensitivity.yaml
#
# Only `systems` is replaced (the Snakefile does that for a command-line config naming systems);
# every key not set here keeps config.yaml's value. Names: {form}_{torque}_{scaling}_{failure};
# si2001_1Nm_raw_nofail is config.yaml's spacecraft_literal, residual_1Nm_raw_nofail its
# spacecraft. residual and td0 at the smaller torques are left out: their runs stay bounded
# with long episodes (one residual run at 0.02 N m, scaled, with the failure signal took 264 s
# on the shared machine, against 3-10 s for a literal one), beyond this study's budget.
systems:
  si2001_1Nm_raw_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 1.0}
  si2001_1Nm_raw_fail: {model: spacecraft, critic_update: si2001, torque_scale: 1.0, failure_reward: 1.0}
  si2001_1Nm_scaled_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 1.0, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}
  si2001_1Nm_scaled_fail: {model: spacecraft, critic_update: si2001, torque_scale: 1.0, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], failure_reward: 1.0}
  si2001_0p1Nm_raw_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 0.1}
  si2001_0p1Nm_raw_fail: {model: spacecraft, critic_update: si2001, torque_scale: 0.1, failure_reward: 1.0}
  si2001_0p1Nm_scaled_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 0.1, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}
  si2001_0p1Nm_scaled_fail: {model: spacecraft, critic_update: si2001, torque_scale: 0.1, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], failure_reward: 1.0}
  si2001_0p02Nm_raw_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 0.02}
  si2001_0p02Nm_raw_fail: {model: spacecraft, critic_update: si2001, torque_scale: 0.02, failure_reward: 1.0}
  si2001_0p02Nm_scaled_nofail: {model: spacecraft, critic_update: si2001, torque_scale: 0.02, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}
  si2001_0p02Nm_scaled_fail: {model: spacecraft, critic_update: si2001, torque_scale: 0.02, input_scale: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], failure_reward: 1.0}
  residual_1Nm_raw_nofail: {model: spacecraft, critic_update: residual, torque_scale: 1.0}
  residual_1Nm_raw_fail: {model: spacecraft, critic_update: residual, torque_scale: 1.0, failure_reward: 1.0}
  td0_1Nm_raw_nofail: {model: spacecraft, critic_update: td0, torque_scale: 1.0}
  td0_1Nm_raw_fail: {model: spacecraft, critic_update: td0, torque_scale: 1.0, failure_reward: 1.0}

seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]

# One plane and snapshot (the paper's Table 1 and PCA split: PCA, final policy), and none of the
# optional steps, to keep the job count manageable.
projections:
  pca: {}
snapshots: [final]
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
comparable:
  enabled: false
diagnosis:
  enabled: false
  batches: [own]
td_spectrum:
  enabled: false
truth:
  enabled: false

# The table and figure of every system against the paper's run.
paper_match:
  enabled: true
