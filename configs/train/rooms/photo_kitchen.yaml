# The candidate default: the bundled kitchen model (compact.pt = runs/train/kitchen_only.pt) fine-tuned on its
# kitchen frames 0-499 plus 1500 photo-textured synthetic views whose textures are cut from those same frames:
#   mkdir runs/textures/kitchen-train (links to runs/data/7scenes-reg-al/color/frame-000000..000499.jpg)
#   depthfill make-dataset synth runs/data/synth-photo-k --scenes 100 --views-per-scene 15 --seed 13 \
#       --size 320x240 --photo-textures runs/textures/kitchen-train
# The two TUM rooms stay unseen (scored as held-out rooms); the kitchen's val frames 500-599 stay the in-domain row.
base: _rooms_ft.yaml
name: photo_kitchen
init_from: runs/train/kitchen_only.pt
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/synth-photo-k, split: train}
  val: [{kind: dataset, path: runs/data/7scenes-reg-al, split: val}]
  val_max_frames: 40
optim: {lr: 3.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 50}
train: {iterations: 600, val_every: 300}
