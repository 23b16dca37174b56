# Supplementary, cross-dataset: color_nb's recipe started from the network pre-trained on the synthetic rooms
# (configs/train/compact_synth.yaml, which also runs at 160x128), as the paper pre-trains on SUNCG and
# fine-tunes on rendered reconstructions. Compare with color_nb (7-Scenes only) and compact_synth (synthetic only).
base: color_nb.yaml
name: ablation_color_nb_from_synth
init_from: "${DEPTHFILL_SYNTH_CKPT:-runs/train/compact_synth/model.pt}"  # paper_experiments.sh sets it
