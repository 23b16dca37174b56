# Leave-one-room-out, the kitchen held out, stage b: rooms/holdout_kitchen.yaml (stage a fine-tuned at 320x240
# with the multi-room recipe) on frames turned upright by their poses, from upright_holdout_kitchen_a.
base: holdout_kitchen.yaml
name: rooms_upright_holdout_kitchen
init_from: runs/train/rooms_upright_holdout_kitchen_a/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
