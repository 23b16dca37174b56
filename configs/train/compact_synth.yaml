# Pre-training of the compact model on the synthetic scenes (the paper pre-trains on SUNCG renders).
base: base.yaml
name: compact_synth
data:
  train: [{kind: dataset, path: runs/data/synth, split: train}]
  val: [{kind: dataset, path: runs/data/synth, split: val}]
  color_jitter: 0.3
  val_max_frames: 100
optim: {lr: 1.0e-3, decay_every: 2000, decay_factor: 0.3, warmup: 100}
train: {iterations: 3000, batch_size: 8, val_every: 500, ckpt_every: 250, log_every: 25}
