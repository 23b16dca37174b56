# The last stage of the bundled compact.pt: stage 2 (compact_7scenes_al_ft, the previous compact.pt, sha256
# f730f067...2ec7) fine-tuned 600 steps x 8 on its kitchen frames 0-499 with another camera's look as augmentation
# (data.photometric: per-channel gains, gamma, blur, sensor noise, JPEG), the change that carried the fast network
# better into rooms it never saw. 45 min on the 2-core AVX2 VM in fp32 (300 steps on 2 threads, 300 on one beside
# another run, --resume). Results: docs/model.md (model card). To rerun without stage 2's output:
#   mkdir -p runs/train/compact_7scenes_al_ft && git show 03a8b7f:depthfill/assets/models/compact.pt > runs/train/compact_7scenes_al_ft/model.pt
base: compact_7scenes_al_ft.yaml
name: compact_photo_ft
init_from: runs/train/compact_7scenes_al_ft/model.pt
data: {photometric: 0.3}
optim: {lr: 1.0e-4, decay_every: 400, decay_factor: 0.3, warmup: 25}
train: {iterations: 600, batch_size: 8, val_every: 300, ckpt_every: 100, log_every: 25, threads: 2, progress: false}
