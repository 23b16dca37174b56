# Leave-one-room-out: the kitchen held out. Stage b: stage a fine-tuned at 320x240 with the multi-room recipe.
base: _rooms_ft.yaml
name: rooms_holdout_kitchen
init_from: runs/train/rooms_holdout_kitchen_a/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
optim: {lr: 5.0e-4, decay_every: 250, decay_factor: 0.3, warmup: 50}
train: {iterations: 400}
