# The shipped compact.pt's last stage (compact_photo_ft: stage 2 + 600 steps x 8 with another camera's look) with
# colours the kitchen never had as well: half the frames' hues rotated by a random angle about the grey axis
# (data.hue: 0.5, depthfill.data.augment.hue_rotate). Same start, steps and seed as compact_photo_ft, so the two
# differ only in the hue rotation. To rerun without stage 2's output:
#   mkdir -p runs/train/compact_7scenes_al_ft && git show 03a8b7f:depthfill/assets/models/compact.pt > runs/train/compact_7scenes_al_ft/model.pt
base: compact_photo_ft.yaml
name: compact_hue_ft
data: {photometric: 0.3, hue: 0.5}
