# Not trained yet: holdout_kitchen.yaml (stage b of the fr1 + cabinet model, the kitchen held out) with another
# camera's look as augmentation (data.photometric): the held-out-kitchen counterpart of ../compact_photo_ft.yaml.
base: holdout_kitchen.yaml
name: rooms_holdout_kitchen_photo
data: {photometric: 0.3}
