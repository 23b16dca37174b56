# upright_holdout_cabinet.yaml (kitchen + the upright office desk, the cabinet held out) fine-tuned with another
# camera's look as augmentation (data.photometric: 0.3), as ../compact_photo_ft.yaml did for the shipped network:
# its held-out-cabinet counterpart with the upright office desk. 400 steps at lr 1e-4, 24 min on two fp32 threads.
# Result (docs/model.md, "Upright training"): cabinet (all 58) 22.2 / 33.3 deg, Rel +6% vs Smooth (without it +3%).
base: upright_holdout_cabinet.yaml
name: rooms_upright_holdout_cabinet_photo
init_from: runs/train/rooms_upright_holdout_cabinet/model.pt
data: {photometric: 0.3}
optim: {lr: 1.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 25}
train: {iterations: 400, val_every: 400, ckpt_every: 100, threads: 2}
