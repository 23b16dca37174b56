# The FCN depth -> depth baseline (Table 3): raw depth (+ valid mask) -> completed depth D*, used directly.
# Trained here, its model.pt becomes the bundled depthfill/assets/models/fcn_depth.pt that `--methods fcn` loads
# (or give it with fcn:ckpt=runs/train/fcn_depth/model.pt).
base: base.yaml
name: fcn_depth
model: {inputs: depth, outputs: [depth]}
