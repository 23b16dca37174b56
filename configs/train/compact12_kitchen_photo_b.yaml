# compact12_kitchen_photo.yaml's network, 400 steps more at lr 1e-4 (the default's last-stage rate) with the same
# augmentation: does a slower end keep the training room?
base: compact12_kitchen_photo.yaml
name: compact12_kitchen_photo_b
init_from: runs/train/compact12_kitchen_photo/model.pt
optim: {lr: 1.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 25}
train: {iterations: 400, threads: 1}
