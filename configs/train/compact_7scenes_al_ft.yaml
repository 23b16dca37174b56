# Stage 2 of the shipped network: compact_7scenes_reg_ft (stage 1) fine-tuned on runs/data/7scenes-reg-al: the registered set rebuilt
# with `make-dataset fuse --align-render` (each frame's render shifted <= 3 px so that its occluding contours
# line up with that frame's raw depth). Same losses (angular, holes x10); 600 steps, lr 1e-4, x0.3 at 400.
base: compact_7scenes_reg_ft.yaml
name: compact_7scenes_al_ft
init_from: runs/train/compact_7scenes_reg_ft/model.pt
data:
  train: [{kind: dataset, path: runs/data/7scenes-reg-al, split: train}]   # frames 0-499
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]       # frames 500-599
optim: {lr: 1.0e-4, decay_every: 400, decay_factor: 0.3, warmup: 25}
train: {iterations: 600, val_every: 200, ckpt_every: 200, threads: 2}
