# Example scene for E1's touching variant: 5 objects, three pairs touching
# (generate_scene(seed=10, allow_touching=True), rounded). Validate with min_gap=0.
# Positions in metres (world = workspace frame), yaw in radians.
name: example_5_touching
objects:
- name: foam_brick_weighted
  position: [0.403, 0.768]
  yaw: -2.29
- name: glass_block
  position: [0.526, 0.832]
  yaw: -0.47
- name: wood_block
  position: [0.509, 0.277]
  yaw: -2.27
- name: rubber_block
  position: [0.327, 0.848]
  yaw: -1.04
- name: wood_bar_weighted
  position: [0.27, 0.59]
  yaw: 0.94
