# The shipped compact.pt's last stage (compact_photo_ft) with a stronger look of another camera (data.photometric:
# 0.5 instead of 0.3: gains in [0.5, 1.5], gamma in [0.67, 1.5], noise up to 5% of the range); the same start,
# steps and seed. To rerun without stage 2's output:
#   mkdir -p runs/train/compact_7scenes_al_ft && git show 03a8b7f:depthfill/assets/models/compact.pt > runs/train/compact_7scenes_al_ft/model.pt
base: compact_photo_ft.yaml
name: compact_photo5_ft
data: {photometric: 0.5}
