# Table 2 "DD": color -> depth derivatives (8 directions, D(p) - D(p + o), metres per network pixel). A
# boundary head as in color_nb, so that "DD with B" and "DD without B" come from one network, as for N.
base: base.yaml
name: ablation_color_dd
model: {inputs: color, outputs: [derivatives, boundaries]}
loss: {weights: {derivatives: 10.0}}
