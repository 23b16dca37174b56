# Fine-tuning of the synthetic pre-trained compact model on 7-Scenes (rendered reconstruction) frames 0-499;
# validation on frames 500-599. Produces the default checkpoint (see docs/model.md).
base: base.yaml
name: compact_7scenes
init_from: runs/train/compact_synth/model.pt
data:
  train: [{kind: dataset, path: runs/data/7scenes, split: train}]
  val: [{kind: dataset, path: runs/data/7scenes, split: val}]
  color_jitter: 0.3
optim: {lr: 5.0e-4, decay_every: 1000, decay_factor: 0.3, warmup: 50}
train: {iterations: 2500, batch_size: 8, val_every: 500, ckpt_every: 250, log_every: 25}
