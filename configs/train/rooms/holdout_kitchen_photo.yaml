# holdout_kitchen.yaml (stage b of the fr1 + cabinet model, the kitchen held out) with another camera's look as
# augmentation (data.photometric): the held-out-kitchen counterpart of ../compact_photo_ft.yaml (the shipped
# compact.pt's last stage). 400 steps, 40 min on one fp32 thread; on the kitchen val frames it never saw (every 4th):
# Rel -21% vs Smooth as shipped, -34% adapted, -35% sequence-adapted (docs/model.md, docs/history/heldout-log.md).
base: holdout_kitchen.yaml
name: rooms_holdout_kitchen_photo
data: {photometric: 0.3}
