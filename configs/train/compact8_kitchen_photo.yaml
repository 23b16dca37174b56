# compact8_kitchen.yaml (the bundled fast network's recipe) with another camera's look as augmentation
# (data.photometric; depthfill.train.data.photometric_augment), scored on the TUM rooms it never saw.
base: compact8_kitchen.yaml
name: compact8_kitchen_photo
data: {photometric: 0.3}
