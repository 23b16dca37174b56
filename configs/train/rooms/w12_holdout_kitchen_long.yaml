# The kitchen-free counterpart of ../compact12_kitchen_long.yaml (the bundled compact.pt's last stage):
# w12_holdout_kitchen_b.yaml's network, 1500 steps more at lr 2e-4 decaying with half the augmentation
# (data.photometric 0.15), on the fr1 + cabinet frames. Scored on the kitchen's val frames, which it never saw.
base: w12_holdout_kitchen_b.yaml
name: w12_holdout_kitchen_long
init_from: runs/train/w12_holdout_kitchen_b/model.pt
optim: {lr: 2.0e-4, decay_every: 500, decay_factor: 0.4, warmup: 25}
train: {iterations: 1500, val_every: 500, threads: 1}
data: {photometric: 0.15}
