# Table 1 "depth": raw depth (+ valid mask) -> normals + boundaries.
base: base.yaml
name: ablation_depth_nb
model: {inputs: depth, outputs: [normals, boundaries]}
