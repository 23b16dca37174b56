# The bundled compact.pt's recipe, one stage more: compact_photo_ft's output fine-tuned 600 steps x 8 on the same
# kitchen frames 0-499 with the camera rolled about its optical axis as augmentation (data.roll: half the frames
# turned by an angle uniform in [-90, 90] degrees, images, targets and normals alike) beside another camera's look.
# Why: the kitchen was filmed upright (roll within about +-10 degrees) and a hand-held camera is not: on the office
# desk (TUM fr1/rpy) the network's normal error grows with the frame's roll (correlation 0.82; 33 degrees upright,
# 52 beyond 60 degrees of roll), and the rolled frames turned upright before the network get 32 degrees instead of 47.
# Trained (55 min on one fp32 thread), not shipped: roll-invariant (the most rolled frames 52 -> 39 degrees) but the
# upright prior lost: office desk -29% vs Smooth as before, cabinet -0% -> +4%, kitchen val 0.0122 -> 0.0127
# (docs/model.md, "The camera's roll").
# To rerun without compact_photo_ft's output:
#   mkdir -p runs/train/compact_photo_ft && git show ea00178:depthfill/assets/models/compact.pt > runs/train/compact_photo_ft/model.pt
base: compact_photo_ft.yaml
name: compact_roll_ft
init_from: runs/train/compact_photo_ft/model.pt
data: {photometric: 0.3, roll: 90}
train: {threads: 1}
