# Fine-tuning of the synthetic pre-trained compact model (compact_synth.yaml) on 7-Scenes frames 0-499 at
# full resolution (320x240); validation on frames 500-599. A width-16 kitchen network on the unregistered frames;
# the bundled compact.pt's recipe is the chain its MANIFEST.json lists (compact_7scenes_reg.yaml ...
# compact12_kitchen_long.yaml; docs/model.md, model card).
base: base.yaml
name: compact_7scenes
init_from: runs/train/compact_synth/model.pt
data:
  train: [{kind: dataset, path: runs/data/7scenes, split: train}]   # frames 0-499
  val: [{kind: dataset, path: runs/data/7scenes, split: val}]       # frames 500-599
  color_jitter: 0.3
loss: {unobserved_weight: 3.0}   # emphasise raw-hole pixels, where completion needs the normals
optim: {lr: 5.0e-4, decay_every: 1000, decay_factor: 0.3, warmup: 50}
train: {iterations: 1500, batch_size: 8, val_every: 300, ckpt_every: 150, log_every: 25}
