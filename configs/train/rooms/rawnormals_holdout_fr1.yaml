# Leave-one-room-out, the office desk (tum-fr1-rpy) held out: "color+rawnormals" from rooms_holdout_fr1.
base: _rawnormals_ft.yaml
name: rawnormals_holdout_fr1
init_from: runs/train/rooms_holdout_fr1/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/tum-fr1-rpy, split: train}]
  val_max_frames: 40
