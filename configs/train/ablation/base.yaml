# Shared by the ablation networks (the paper's Tables 1, 2, 4 and the supplementary experiments): the compact
# U-Net at half resolution (frames resized to 160x128 at load, the network runs at 160x128 at inference too),
# one schedule for all, so that the variants differ only in what each file says. 600 steps x 8 = 4,800 images
# per run: 4-7 minutes on one CPU core (threads: 1) with another training on the other core.
#
# The data path is written once, here, and read from the environment:
#   DEPTHFILL_DATA=runs/data/7scenes-reg depthfill train configs/train/ablation/color_nb.yaml --out DIR
# (default runs/data/7scenes; the split names train / val are the dataset's).
base: ../base.yaml
name: ablation
model: {native_width: 160}
data:
  train: [{kind: dataset, path: "${DEPTHFILL_DATA:-runs/data/7scenes}", split: train}]
  val: [{kind: dataset, path: "${DEPTHFILL_DATA:-runs/data/7scenes}", split: val}]
  size: [128, 160]
  color_jitter: 0.3
  val_max_frames: 50
optim: {lr: 1.0e-3, decay_every: 1000, decay_factor: 0.3, warmup: 50}
train: {iterations: 600, batch_size: 8, val_every: 500, ckpt_every: 250, log_every: 25}
