# Leave-one-room-out: the kitchen held out, so no kitchen-trained start: from scratch on the office desk
# (358) + the cabinet (58, x3). Stage a: 192x144 (~3x cheaper per step), paper's 1 - cos loss, RMSprop 1e-3.
base: ../base.yaml
name: rooms_holdout_kitchen_a
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
  size: [144, 192]
  color_jitter: 0.4
optim: {lr: 1.0e-3, decay_every: 700, decay_factor: 0.3, warmup: 100}
train: {iterations: 1000, batch_size: 8, val_every: 800, ckpt_every: 200, log_every: 25, threads: 1, progress: false}
