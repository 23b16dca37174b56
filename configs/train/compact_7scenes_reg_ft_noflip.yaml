# compact_7scenes_reg_ft without horizontal flips. The Kinect's holes and the TSDF targets' errors are not
# mirror-symmetric (the IR shadow lies on one side of near objects; the rendered silhouettes there sit ~1 px
# off the color edges, docs/model.md), so a flipped image teaches the opposite offset.
base: compact_7scenes_reg_ft.yaml
name: compact_7scenes_reg_ft_noflip
data: {flip: false}
