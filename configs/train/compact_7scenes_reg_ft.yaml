# The session-2 model (compact_7scenes_reg_long) fine-tuned for the raw holes: angular normal loss and the
# raw-hole pixels weighted x10 (each alone: docs/model.md). Fresh RMSprop state, short warm-up, lr 3e-4 then
# x0.3 at 600. compact_7scenes_reg_ft_noflip.yaml is the same without horizontal flips.
base: compact_7scenes_reg.yaml
name: compact_7scenes_reg_ft
init_from: runs/train/compact_7scenes_reg_long/model.pt
loss: {normal_loss: angular, unobserved_weight: 10.0}
optim: {lr: 3.0e-4, decay_every: 600, decay_factor: 0.3, warmup: 50}
train: {iterations: 900, val_every: 300, ckpt_every: 150, threads: 1, progress: false}
