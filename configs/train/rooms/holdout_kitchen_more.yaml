# holdout_kitchen_roll.yaml without the roll: the same 600 steps x 8 at lr 1e-4 from rooms_holdout_kitchen_photo with
# the photometric augmentation only, to tell the roll's part of that run's gain in the held-out kitchen from the
# steps' part.
base: holdout_kitchen_roll.yaml
name: rooms_holdout_kitchen_more
data: {roll: 0}
