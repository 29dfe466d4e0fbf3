# The default before the first-30 study (issue 59, 2026-12-25): 1 update every 4 decisions
# throughout and the paper's tau. Everything not named here is the default. For comparison:
#
#   reacher-train --config configs/previous-default.yaml --run-id previous-default
#
# (docs/benchmarks/first-30.md compares the two, paired by seed)
ddpg:
  update_every: 4
  gradient_steps: 1
  early_update_every: null
  tau: 0.005
