# compact_7scenes_reg continued: the same run resumed from its step-1500 checkpoint for 1000 more steps (the lr
# schedule is a function of the step: 3e-4 from step 1200, 9e-5 from step 2400).
#   cp -r runs/train/compact_7scenes_reg runs/train/compact_7scenes_reg_long
#   depthfill train configs/train/compact_7scenes_reg_long.yaml --resume
base: compact_7scenes_reg.yaml
name: compact_7scenes_reg_long
train: {iterations: 2500}
