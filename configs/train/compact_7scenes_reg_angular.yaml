# The session-2 model (compact_7scenes_reg_long) fine-tuned with the angular normal loss (the angle itself, an L1
# on it) in place of 1 - cos: 60% of the raw-hole pixels of the val frames lie on an occluding edge, where the
# target is one side or the other; 1 - cos is minimised by their blend, the angle by the likelier side.
# Fresh RMSprop state, short warm-up, lr 3e-4 then x0.3 at 600 (as compact_7scenes_reg_holes.yaml).
base: compact_7scenes_reg.yaml
name: compact_7scenes_reg_angular
init_from: runs/train/compact_7scenes_reg_long/model.pt
loss: {normal_loss: angular}
optim: {lr: 3.0e-4, decay_every: 600, decay_factor: 0.3, warmup: 50}
train: {iterations: 900, val_every: 300, ckpt_every: 150, threads: 1, progress: false}
