# Supplementary, normal target: normals computed from the raw sensor depth (valid only where it was observed)
# instead of the rendered normals (color_nb).
base: color_nb.yaml
name: ablation_color_nb_target_raw
data: {normal_target: raw}
