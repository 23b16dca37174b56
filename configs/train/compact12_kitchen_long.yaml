# compact12_kitchen_b.yaml's network, 1500 steps more on the kitchen frames 0-499 at lr 2e-4 decaying, with half
# the augmentation (data.photometric 0.15): does the width-12 network win back its training room (val Rel 0.0130
# against the default's 0.0122) with more steps, and what does that cost in the rooms it never saw?
base: compact12_kitchen_b.yaml
name: compact12_kitchen_long
init_from: runs/train/compact12_kitchen_b/model.pt
optim: {lr: 2.0e-4, decay_every: 500, decay_factor: 0.4, warmup: 25}
train: {iterations: 1500, val_every: 500, threads: 1}
data: {photometric: 0.15}
