# Trained only for 300 of its 600 steps so far (--iterations 300, 17 min with 2 fp32 threads on the 2-core AVX2 VM;
# unadapted results in docs/model.md, "The fast network"): the bundled compact.pt fine-tuned on its
# kitchen frames 0-499 with another camera's look as augmentation (data.photometric), the change that carried the
# fast network better into rooms it never saw (docs/model.md, "The fast network"). Score it with
# benchmarks/heldout_rooms.py on tum-fr1-rpy (every 6) and tum-fr3-cabinet (every 1) against compact.pt, and its
# held-out-kitchen counterpart (rooms/holdout_kitchen_photo.yaml) on the kitchen val frames, before shipping.
base: compact_7scenes_al_ft.yaml
name: compact_photo_ft
init_from: depthfill/assets/models/compact.pt
data: {photometric: 0.3}
optim: {lr: 1.0e-4, decay_every: 400, decay_factor: 0.3, warmup: 25}
train: {iterations: 600, batch_size: 8, val_every: 300, ckpt_every: 100, log_every: 25, threads: 2, progress: false}
