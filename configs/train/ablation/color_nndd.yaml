# Table 2 "N+DD": color -> normals + depth derivatives (+ boundaries, for the with / without B rows).
base: base.yaml
name: ablation_color_nndd
model: {inputs: color, outputs: [normals, derivatives, boundaries]}
loss: {weights: {derivatives: 10.0}}
