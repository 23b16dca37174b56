# Supplementary, loss pixel set: normal loss only on pixels the sensor missed (color_nb uses both).
base: color_nb.yaml
name: ablation_color_nb_pixels_unobserved
loss: {pixels: unobserved}
