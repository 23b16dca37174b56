# The width-12 recipe (../compact12_kitchen_photo.yaml) with the kitchen held out: the fr1 + cabinet model
# (holdout_kitchen.yaml) narrowed to width 12 and fine-tuned 1000 steps x 8 on those two rooms with another camera's
# look as augmentation, as fast_holdout_kitchen_photo.yaml does at width 8. Scored on the kitchen's val frames,
# which it never saw (docs/model.md, "The fast network": a network between the two).
base: fast_holdout_kitchen_photo.yaml
name: w12_holdout_kitchen_photo
model: {width: 12}
