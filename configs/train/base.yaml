# Every training key with its default (mirrors depthfill.train.config.DEFAULTS). Other configs say `base: base.yaml`.
name: base
seed: 0
model:
  arch: compact          # compact (CPU U-Net) | paper (VGG-16 SegNet of the original)
  inputs: color          # color | depth | both
  outputs: [normals, boundaries]   # any of normals, boundaries, depth, derivatives
  width: 16
  levels: 4
  native_width: 320
init_from: null          # checkpoint to start from (fine-tuning)
data:
  train: []              # sources: {kind: dataset, path: DIR, split: train} | {kind: toy, n: 16, height: 64, width: 80}
                         # a dataset source may add first/last and upright: z (frames turned upright by their poses)
  val: []
  normal_target: rendered   # rendered | raw
  size: null             # [height, width] resize at load; null = as stored
  crop: null             # [height, width] random crop; null = whole frames
  flip: true
  color_jitter: 0.2
  photometric: 0.0     # another camera's look (white balance, gamma, blur, noise, JPEG), strength; 0 = off
  roll: 0.0            # half the frames rolled about the optical axis by up to this many degrees; 0 = off
  hue: 0.0             # probability of a frame's hues rotated by a random angle (the grey axis kept); 0 = off
  cache: true
  val_max_frames: null
loss:
  weights: {normals: 1.0, boundaries: 1.0, depth: 1.0, derivatives: 1.0}
  class_weights: [1.0, 100.0, 100.0]   # none, occlusion, crease (the original's)
  pixels: both           # observed | unobserved | both
  unobserved_weight: 1.0 # normal-loss weight of unobserved (raw-hole) pixels relative to observed ones
  normal_loss: cosine    # cosine (1 - cos, the original's) | angular (the angle in radians, an L1 on it)
optim:
  name: rmsprop          # rmsprop (the original) | adam
  lr: 1.0e-3
  alpha: 0.99
  eps: 1.0e-8
  momentum: 0.0
  weight_decay: 0.0
  decay_every: 100000    # lr x decay_factor every this many steps
  decay_factor: 0.2
  warmup: 0
train:
  iterations: 1000
  batch_size: 4
  precision: auto        # auto (bf16 where supported) | bf16 | fp32
  threads: 2
  log_every: 10
  val_every: 500
  ckpt_every: 500
  progress: true
  tensorboard: false     # only if tensorboard is installed
out: null                # default runs/train/<name>
