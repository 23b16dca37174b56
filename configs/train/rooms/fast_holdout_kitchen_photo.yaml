# fast_holdout_kitchen.yaml with another camera's look as augmentation (data.photometric: per-channel gains,
# gamma, blur, noise, JPEG; depthfill.train.data.photometric_augment): does it carry the fr1 + cabinet network
# better into the kitchen it never saw? Same init, steps and seed as fast_holdout_kitchen.
base: fast_holdout_kitchen.yaml
name: fast_holdout_kitchen_photo
data: {photometric: 0.3}
