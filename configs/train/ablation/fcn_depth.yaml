# The FCN depth -> depth baseline (Table 3): raw depth (+ valid mask) -> completed depth D*, used directly.
# Its default output runs/train/fcn_depth/model.pt is what `depthfill benchmark --methods fcn` loads.
base: base.yaml
name: fcn_depth
model: {inputs: depth, outputs: [depth]}
