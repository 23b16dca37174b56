# Leave-one-room-out, the kitchen held out: rooms_holdout_kitchen (fr1 + cabinet) fine-tuned on the same two rooms
# plus 1500 photo-textured synthetic views whose textures are cut from those two rooms' frames only:
#   depthfill make-dataset synth runs/data/synth-photo-tum --scenes 100 --views-per-scene 15 --seed 11 \
#       --size 320x240 --photo-textures runs/data/tum-fr1-rpy,runs/data/tum-fr3-cabinet
# The real rooms are listed twice (the cabinet six times) so that about 40% of the frames drawn are real.
base: _rooms_ft.yaml
name: photo_holdout_kitchen
init_from: runs/train/rooms_holdout_kitchen/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/synth-photo-tum, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
optim: {lr: 3.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 50}
train: {iterations: 600, val_every: 300}
