# End to end in well under a minute on 2 cores: toy scenes, 64x80, 30 steps.
base: base.yaml
name: debug
data:
  train: [{kind: toy, n: 8, seed: 0, height: 64, width: 80}]
  val: [{kind: toy, n: 2, seed: 1000, height: 64, width: 80}]
model: {native_width: 80}
train: {iterations: 30, batch_size: 2, log_every: 5, val_every: 15, ckpt_every: 15}
