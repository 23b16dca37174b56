# Leave-one-room-out, the kitchen held out: "color+rawnormals" from rooms_holdout_kitchen (fr1 + cabinet).
base: _rawnormals_ft.yaml
name: rawnormals_holdout_kitchen
init_from: runs/train/rooms_holdout_kitchen/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
