# Leave-one-room-out: tum-fr3-cabinet held out. Trained on the kitchen (frames 0-499) + the office desk (all 358).
base: _rooms_ft.yaml
name: rooms_holdout_cabinet
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
  val: [{kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}]
  val_max_frames: 40
