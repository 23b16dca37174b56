# Leave-one-room-out, the cabinet (tum-fr3-cabinet) held out: rooms_holdout_cabinet (kitchen + fr1) fine-tuned on the
# same two rooms plus 1500 photo-textured synthetic views whose textures are cut from those two rooms' frames:
#   depthfill make-dataset synth runs/data/synth-photo-kf --scenes 100 --views-per-scene 15 --seed 14 \
#       --size 320x240 --photo-textures runs/textures/kitchen-train,runs/data/tum-fr1-rpy
base: _rooms_ft.yaml
name: photo_holdout_cabinet
init_from: runs/train/rooms_holdout_cabinet/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/synth-photo-kf, split: train}
  val: [{kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}]
  val_max_frames: 40
optim: {lr: 3.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 50}
train: {iterations: 600, val_every: 300}
