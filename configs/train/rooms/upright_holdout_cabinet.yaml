# Leave-one-room-out, the cabinet held out: rooms/holdout_cabinet.yaml (kitchen frames 0-499 + the office desk)
# with the office desk's frames turned upright by their poses (`upright: z`, TUM's world up), so that the
# hand-held, rolling fr1/rpy camera does not teach the network that gravity may point anywhere in the image.
base: holdout_cabinet.yaml
name: rooms_upright_holdout_cabinet
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train, upright: z}
