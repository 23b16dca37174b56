# The shipped compact.pt's last stage (compact_photo_ft: photometric 0.3) run twice as long: 1200 steps x 8, the lr
# decay at 800 instead of 400; the same start and seed. To rerun without stage 2's output:
#   mkdir -p runs/train/compact_7scenes_al_ft && git show 03a8b7f:depthfill/assets/models/compact.pt > runs/train/compact_7scenes_al_ft/model.pt
base: compact_photo_ft.yaml
name: compact_photo_long_ft
optim: {decay_every: 800}
train: {iterations: 1200, val_every: 600}
