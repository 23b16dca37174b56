# compact12_kitchen_photo.yaml's network, 400 steps more at lr 1e-4 without the augmentation: the training room's
# look only at the end.
base: compact12_kitchen_photo_b.yaml
name: compact12_kitchen_b
data: {photometric: 0.0}
