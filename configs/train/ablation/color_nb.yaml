# Table 1 "color" / Table 2 "N" (with and without B from one network) / the reference of the supplementary
# variants: color -> normals + boundaries, rendered normal targets, loss on all pixels.
base: base.yaml
name: ablation_color_nb
model: {inputs: color, outputs: [normals, boundaries]}
