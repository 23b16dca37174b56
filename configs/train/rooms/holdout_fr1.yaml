# Leave-one-room-out: tum-fr1-rpy held out. Trained on the kitchen (frames 0-499) + the cabinet (all 58).
base: _rooms_ft.yaml
name: rooms_holdout_fr1
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/tum-fr1-rpy, split: train}]
  val_max_frames: 40
