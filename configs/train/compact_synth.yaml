# Pre-training of the compact model on the synthetic scenes (the paper pre-trains on SUNCG renders), at half
# resolution (160x128) where the CPU trains ~4x more images per second; fine-tuning (compact_7scenes.yaml)
# runs at full resolution.
base: base.yaml
name: compact_synth
model: {native_width: 160}       # validation runs the net at 160x128 too
data:
  train: [{kind: dataset, path: runs/data/synth, split: train}]
  val: [{kind: dataset, path: runs/data/synth, split: val}]
  size: [128, 160]
  color_jitter: 0.3
  val_max_frames: 100
optim: {lr: 1.0e-3, decay_every: 2000, decay_factor: 0.3, warmup: 100}
train: {iterations: 3000, batch_size: 16, val_every: 500, ckpt_every: 250, log_every: 25}
