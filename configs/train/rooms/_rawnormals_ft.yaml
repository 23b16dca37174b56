# The "color+rawnormals" variant (not the paper's): the network sees the color and the raw depth's normals
# (with their mask), so that in a room it never saw it can carry the observed surfaces' orientation into the
# holes. Fine-tuned from a color-only leave-one-room-out model whose first convolution is extended with zero
# weights for the 4 new channels (it starts out as that model); the multi-room recipe otherwise.
base: _rooms_ft.yaml
model: {inputs: color+rawnormals}
optim: {lr: 3.0e-4, decay_every: 300, decay_factor: 0.3, warmup: 50}
train: {iterations: 600, val_every: 300}
