# Shared recipe of the multi-room fine-tunes: the session-3 kitchen model (depthfill/assets/models/compact.pt
# at commit 30ffdde, copied to runs/train/kitchen_only.pt) fine-tuned on several rooms at 320x240, angular
# normal loss, raw holes x10, flips, colour jitter 0.4. The small cabinet set (58 frames) is listed three
# times so that each room is seen about as often as its views warrant.
base: ../compact_7scenes_al_ft.yaml
init_from: runs/train/kitchen_only.pt
data:
  color_jitter: 0.4
loss: {normal_loss: angular, unobserved_weight: 10.0}
optim: {lr: 3.0e-4, decay_every: 500, decay_factor: 0.3, warmup: 50}
train: {iterations: 700, batch_size: 8, val_every: 350, ckpt_every: 100, log_every: 25, threads: 1, progress: false}
