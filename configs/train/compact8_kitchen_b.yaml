# The fast network, stage 2: compact8_kitchen (the width-8 narrowing of compact.pt, 1000 steps) trained 1000 steps
# more at a lower learning rate (its val normals were still falling: 15.0° -> 13.4° from step 500 to 1000).
base: compact8_kitchen.yaml
name: compact8_kitchen_b
init_from: runs/train/compact8_kitchen/model.pt
optim: {lr: 2.0e-4, decay_every: 600, decay_factor: 0.3, warmup: 25}
