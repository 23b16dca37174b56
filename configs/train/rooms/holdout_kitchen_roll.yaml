# The kitchen-free counterpart of ../compact_roll_ft.yaml: the fr1 + cabinet model with the photometric
# augmentation (holdout_kitchen_photo.yaml's output) fine-tuned 600 steps x 8 at lr 1e-4 on its two rooms with
# the roll augmentation (data.roll: 90) beside another camera's look; scored on the kitchen it never saw (every 4th
# val frame): -29% vs Smooth as shipped (holdout_kitchen_photo: -21%), -34% adapted (-34%); 55 min on one fp32 thread.
base: holdout_kitchen_photo.yaml
name: rooms_holdout_kitchen_roll
init_from: runs/train/rooms_holdout_kitchen_photo/model.pt
data: {photometric: 0.3, roll: 90}
optim: {lr: 1.0e-4, decay_every: 400, decay_factor: 0.3, warmup: 25}
train: {iterations: 600, val_every: 300, ckpt_every: 100, threads: 1}
