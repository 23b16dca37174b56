# The shipped network: the kitchen (frames 0-499; 500-599 stay out as the in-domain val set) + the office
# desk (all 358) + the cabinet (all 58, listed three times). Same recipe as the leave-one-room-out runs.
base: _rooms_ft.yaml
name: rooms_all
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
optim: {decay_every: 350}
train: {iterations: 500}
