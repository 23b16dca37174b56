# Leave-one-room-out, the kitchen held out: rooms/holdout_kitchen_a.yaml (from scratch on the office desk + the
# cabinet x3, 192x144) with every TUM frame turned upright by its pose (`upright: z`, TUM's world up).
base: holdout_kitchen_a.yaml
name: rooms_upright_holdout_kitchen_a
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
