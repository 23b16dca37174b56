# Leave-one-room-out, the kitchen held out, stage b: rooms/holdout_kitchen.yaml (stage a fine-tuned at 320x240
# with the multi-room recipe) on frames turned upright by their poses, from upright_holdout_kitchen_a.
# Result (docs/model.md, "Upright training"; 30 + 41 min on one fp32 thread): kitchen val (every 4th) normals
# 36.5 / 51.2 deg, Rel -25% vs Smooth, adapted -30% (as recorded, rooms_holdout_kitchen: 38.3 / 49.0, -27%, -29%).
base: holdout_kitchen.yaml
name: rooms_upright_holdout_kitchen
init_from: runs/train/rooms_upright_holdout_kitchen_a/model.pt
data:
  train:
    - {kind: dataset, path: runs/data/tum-fr1-rpy, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
    - {kind: dataset, path: runs/data/tum-fr3-cabinet, split: train, upright: z}
