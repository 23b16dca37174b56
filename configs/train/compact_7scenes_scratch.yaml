# The compact model trained on 7-Scenes alone (no synthetic pre-training): the shipped default checkpoint.
# (It was run with iterations 4000 cut to 3000 by --iterations; the lr schedule does not depend on it.)
base: base.yaml
name: compact_7scenes_scratch
data:
  train: [{kind: dataset, path: runs/data/7scenes, split: train}]   # frames 0-499
  val: [{kind: dataset, path: runs/data/7scenes, split: val}]       # frames 500-599
  color_jitter: 0.3
optim: {lr: 1.0e-3, decay_every: 1500, decay_factor: 0.3, warmup: 100}
train: {iterations: 3000, batch_size: 8, val_every: 500, ckpt_every: 250, log_every: 25}
