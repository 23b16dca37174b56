# Table 2 "D" (direct depth) and Table 4's color -> depth network: color -> depth (metres), SmoothL1 on D*.
base: base.yaml
name: ablation_color_d
model: {inputs: color, outputs: [depth]}
