# The compact model on the *registered* 7-Scenes set (make-dataset fuse --rig 7scenes): color, raw depth and
# targets all in the color camera's frame. Same recipe as compact_7scenes_scratch otherwise.
base: base.yaml
name: compact_7scenes_reg
data:
  train: [{kind: dataset, path: runs/data/7scenes-reg, split: train}]   # frames 0-499
  val: [{kind: dataset, path: runs/data/7scenes-reg, split: val}]       # frames 500-599
  color_jitter: 0.3
optim: {lr: 1.0e-3, decay_every: 1200, decay_factor: 0.3, warmup: 100}
train: {iterations: 1500, batch_size: 8, val_every: 500, ckpt_every: 250, log_every: 25, threads: 1}
