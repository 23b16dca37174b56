# Leave-one-room-out, the cabinet held out: rooms/holdout_cabinet.yaml (kitchen frames 0-499 + the office desk)
# with the office desk's frames turned upright by their poses (`upright: z`, TUM's world up), so that the
# hand-held, rolling fr1/rpy camera does not teach the network that gravity may point anywhere in the image.
# Result (docs/model.md, "Upright training"; 73 min on one fp32 thread): cabinet (all 58) normals 23.6 / 29.5 deg
# (all / holes), Rel +3% vs Smooth, adapted +8% (as recorded: 39.4 / 43.8 deg, +30%, +8%; its start: 34.3 / 30.9, -1%).
base: holdout_cabinet.yaml
name: rooms_upright_holdout_cabinet
data:
  train:
    - {kind: dataset, path: runs/data/7scenes-reg-al, split: train}
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train, upright: z}
