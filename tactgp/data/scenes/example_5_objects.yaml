# Example scene: 5 catalogue objects, footprints >= 20 mm apart (generate_scene(seed=0), rounded).
# Format: tactgp/robot/scene.py. Positions in metres (world = workspace frame), yaw in radians.
name: example_5_objects
objects:
- name: plastic_case
  position: [0.361, 0.681]
  yaw: 2.59
- name: plastic_bar_fine
  position: [0.456, 0.073]
  yaw: -3.12
- name: rubber_bar_ribbed
  position: [0.148, 0.76]
  yaw: 1.44
- name: rubber_mat
  position: [0.242, 0.434]
  yaw: 0.26
- name: wood_bar_grooved
  position: [0.399, 0.419]
  yaw: 0.95
