# Table 1 "both": color + raw depth -> normals + boundaries.
base: base.yaml
name: ablation_both_nb
model: {inputs: both, outputs: [normals, boundaries]}
