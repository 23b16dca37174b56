# The `paper` architecture (VGG-16 SegNet of the original, docs/model.md) with color_nb's recipe: the same data,
# resolution (160x128) and schedule as the compact U-Net of color_nb, so that the two architectures are
# compared like for like on a CPU-sized run (the original trained for days on a GPU, from ImageNet weights;
# this one starts from random weights).
base: color_nb.yaml
name: ablation_paper_nb
model: {arch: paper}
