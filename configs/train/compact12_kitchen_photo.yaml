# Between the default and the fast network: compact_7scenes_al_ft (the bundled compact.pt before its photometric
# fine-tune; see compact_photo_ft.yaml for how to get it) narrowed to width 12 (widths 12-24-48-96-192), then the
# fast network's recipe (compact8_kitchen_photo.yaml: 1000 steps x 8 on the kitchen frames 0-499, another camera's
# look as augmentation). Does a network between the two keep the default's training room and the fast one's
# rooms it never saw? docs/model.md, "The fast network".
base: compact8_kitchen.yaml
name: compact12_kitchen_photo
model: {width: 12}
data: {photometric: 0.3}
train: {threads: 2}
