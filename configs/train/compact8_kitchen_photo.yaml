# The bundled fast network (compact-w8.pt): compact8_kitchen.yaml (the previous compact.pt, stage 2, narrowed to width 8, 1000 steps x 8 on
# the kitchen frames 0-499) with another camera's look as augmentation (data.photometric;
# depthfill.train.data.photometric_augment). Held out it completes better than without (docs/model.md, "The fast
# network"); in its training room 4 points worse.
base: compact8_kitchen.yaml
name: compact8_kitchen_photo
data: {photometric: 0.3}
