# The fast network's recipe (configs/train/compact8_kitchen.yaml: narrow to width 8, fine-tune 1000 steps x 8)
# with the kitchen held out: the fr1 + cabinet model (holdout_kitchen.yaml) narrowed and fine-tuned on those two
# rooms with their multi-room recipe. Scored on the kitchen's val frames, which it never saw.
base: holdout_kitchen.yaml
name: fast_holdout_kitchen
init_from: runs/train/rooms_holdout_kitchen/model.pt   # narrowed to width 8 at the start (depthfill.model.narrow)
model: {width: 8}
optim: {lr: 5.0e-4, decay_every: 600, decay_factor: 0.3, warmup: 50}
train: {iterations: 1000, batch_size: 8, val_every: 500, ckpt_every: 100, log_every: 25, threads: 1, progress: false}
