# The registered-set recipe started from the synthetic pre-training (compact_synth), as the paper pre-trains
# on SUNCG; a shorter schedule (1500 steps, lr x0.3 at 600 and 1200). A candidate, measured beside the
# shipped model in docs/model.md.
base: compact_7scenes_reg.yaml
name: compact_7scenes_reg_from_synth
init_from: runs/train/compact_synth/model.pt
optim: {decay_every: 600}
train: {iterations: 1500, threads: 2}
