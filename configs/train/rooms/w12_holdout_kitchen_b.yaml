# The kitchen-free counterpart of ../compact12_kitchen_b.yaml: w12_holdout_kitchen_photo.yaml's network, 400 steps
# more at lr 1e-4 without the augmentation, on the fr1 + cabinet frames (the kitchen held out).
base: w12_holdout_kitchen_photo.yaml
name: w12_holdout_kitchen_b
init_from: runs/train/w12_holdout_kitchen_photo/model.pt
optim: {lr: 1.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 25}
train: {iterations: 400, threads: 1}
data: {photometric: 0.0}
