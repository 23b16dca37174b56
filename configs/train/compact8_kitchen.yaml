# A narrower network for CPUs without bf16: compact_7scenes_al_ft (the bundled compact.pt before its photometric
# fine-tune; see compact_photo_ft.yaml for how to get it) narrowed to width 8 (each layer keeps the
# channels with the largest BatchNorm |gamma|; 0.49M parameters, ~1/4 of the FLOPs), then fine-tuned on the
# kitchen frames 0-499 with the shipped recipe's losses (angular, raw holes x10).
base: compact_7scenes_al_ft.yaml
name: compact8_kitchen
init_from: runs/train/compact_7scenes_al_ft/model.pt   # narrowed to width 8 at the start (depthfill.model.narrow)
model: {width: 8}
optim: {lr: 5.0e-4, decay_every: 600, decay_factor: 0.3, warmup: 50}
train: {iterations: 1000, batch_size: 8, val_every: 500, ckpt_every: 100, log_every: 25, threads: 1, progress: false}
data:
  val_max_frames: 40
