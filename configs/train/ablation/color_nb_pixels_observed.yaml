# Supplementary, loss pixel set: normal loss only on pixels the sensor observed (color_nb uses both).
base: color_nb.yaml
name: ablation_color_nb_pixels_observed
loss: {pixels: observed}
