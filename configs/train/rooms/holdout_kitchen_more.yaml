# holdout_kitchen_roll.yaml without the roll: the same 600 steps x 8 at lr 1e-4 from rooms_holdout_kitchen_photo with
# the photometric augmentation only, to tell the roll's part of that run's gain in the held-out kitchen from the
# steps' part. Trained (50 min on one fp32 thread): the held-out kitchen (every 4th val frame) -28% vs Smooth as
# shipped (with the roll -29%, before both -21%): the gain is the steps'.
base: holdout_kitchen_roll.yaml
name: rooms_holdout_kitchen_more
data: {roll: 0}
