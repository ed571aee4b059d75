# tactgp's object catalogue: 20 cuboids and bars. Fields, units (SI) and the reasons for
# every value: catalogue.md next to this file. Fixed before any experiment was run; not to
# be tuned to make a result come out.
#
# Stiffness groups (N/m): foam ~500, rubber ~1000, plastic ~2100, wood ~4000, hard ~8100.
# Textures (pitch / height / width, mm): smooth; F20 2.0/0.3/0.5; F23 2.3/0.3/0.5;
# M35 3.5/0.4/1.0; M38 3.8/0.4/1.0; C55 5.5/0.5/1.5; V80 8.0/0.8/2.0; V80L 8.0/0.2/2.0.
objects:
  foam_block:
    description: soft smooth foam block, centred CoM
    material: foam
    length: 0.160
    width: 0.060
    height: 0.080
    mass: 0.080
    com_offset: 0.0
    stiffness: 500
    ridge_pitch: 0.0
    ridge_height: 0.0
    ridge_width: 0.0
    friction: 0.9
  foam_ribbed:
    description: foam with moulded ribs (M35), centred CoM
    material: foam
    length: 0.200
    width: 0.070
    height: 0.070
    mass: 0.100
    com_offset: 0.0
    stiffness: 520
    ridge_pitch: 0.0035
    ridge_height: 0.0004
    ridge_width: 0.0010
    friction: 0.8
  sponge_bar:
    description: coarse-ribbed sponge bar (C55) with a weight near one end
    material: foam
    length: 0.220
    width: 0.050
    height: 0.060
    mass: 0.120
    com_offset: 0.030
    stiffness: 540
    ridge_pitch: 0.0055
    ridge_height: 0.0005
    ridge_width: 0.0015
    friction: 0.85
  foam_brick_weighted:
    description: ribbed foam brick (M38) with an insert off centre
    material: foam
    length: 0.180
    width: 0.060
    height: 0.070
    mass: 0.200
    com_offset: -0.025
    stiffness: 480
    ridge_pitch: 0.0038
    ridge_height: 0.0004
    ridge_width: 0.0010
    friction: 0.8
  rubber_block:
    description: rubber block with tall widely spaced ridges (V80), centred CoM
    material: rubber
    length: 0.150
    width: 0.050
    height: 0.060
    mass: 0.250
    com_offset: 0.0
    stiffness: 1000
    ridge_pitch: 0.0080
    ridge_height: 0.0008
    ridge_width: 0.0020
    friction: 1.0
  rubber_bar_ribbed:
    description: finely ribbed rubber bar (F20), CoM nearly centred
    material: rubber
    length: 0.240
    width: 0.040
    height: 0.055
    mass: 0.300
    com_offset: 0.003
    stiffness: 1050
    ridge_pitch: 0.0020
    ridge_height: 0.0003
    ridge_width: 0.0005
    friction: 0.9
  rubber_mat:
    description: rubber bar with low widely spaced ridges (V80L), CoM off centre
    material: rubber
    length: 0.200
    width: 0.060
    height: 0.055
    mass: 0.250
    com_offset: -0.015
    stiffness: 1100
    ridge_pitch: 0.0080
    ridge_height: 0.0002
    ridge_width: 0.0020
    friction: 0.95
  rubber_grip_bar:
    description: long rubber grip bar (M38), heavy end
    material: rubber
    length: 0.260
    width: 0.045
    height: 0.060
    mass: 0.350
    com_offset: 0.035
    stiffness: 950
    ridge_pitch: 0.0038
    ridge_height: 0.0004
    ridge_width: 0.0010
    friction: 0.9
  plastic_box:
    description: smooth plastic box, CoM nearly centred
    material: plastic
    length: 0.180
    width: 0.070
    height: 0.080
    mass: 0.150
    com_offset: 0.002
    stiffness: 2000
    ridge_pitch: 0.0
    ridge_height: 0.0
    ridge_width: 0.0
    friction: 0.45
  plastic_bar_fine:
    description: finely grooved plastic bar (F23), CoM slightly off centre
    material: plastic
    length: 0.220
    width: 0.040
    height: 0.060
    mass: 0.180
    com_offset: 0.008
    stiffness: 2100
    ridge_pitch: 0.0023
    ridge_height: 0.0003
    ridge_width: 0.0005
    friction: 0.45
  plastic_case:
    description: ribbed plastic case (M35), heavy end
    material: plastic
    length: 0.200
    width: 0.080
    height: 0.090
    mass: 0.200
    com_offset: -0.030
    stiffness: 2050
    ridge_pitch: 0.0035
    ridge_height: 0.0004
    ridge_width: 0.0010
    friction: 0.5
  plastic_crate:
    description: coarse-ribbed plastic crate (C55), CoM off centre
    material: plastic
    length: 0.160
    width: 0.060
    height: 0.070
    mass: 0.220
    com_offset: 0.012
    stiffness: 2200
    ridge_pitch: 0.0055
    ridge_height: 0.0005
    ridge_width: 0.0015
    friction: 0.5
  wood_block:
    description: planed (smooth) wooden block, CoM nearly centred
    material: wood
    length: 0.140
    width: 0.060
    height: 0.060
    mass: 0.300
    com_offset: -0.002
    stiffness: 4000
    ridge_pitch: 0.0
    ridge_height: 0.0
    ridge_width: 0.0
    friction: 0.5
  wood_bar_grooved:
    description: long wooden bar with shallow wide-spaced grooves (V80L), centred CoM
    material: wood
    length: 0.250
    width: 0.045
    height: 0.055
    mass: 0.350
    com_offset: 0.0
    stiffness: 4200
    ridge_pitch: 0.0080
    ridge_height: 0.0002
    ridge_width: 0.0020
    friction: 0.55
  wood_block_ribbed:
    description: finely ribbed wooden block (F20), CoM off centre
    material: wood
    length: 0.180
    width: 0.050
    height: 0.070
    mass: 0.280
    com_offset: 0.015
    stiffness: 4100
    ridge_pitch: 0.0020
    ridge_height: 0.0003
    ridge_width: 0.0005
    friction: 0.55
  wood_bar_weighted:
    description: ribbed wooden bar (M35) with a metal insert at one end
    material: wood
    length: 0.260
    width: 0.040
    height: 0.060
    mass: 0.300
    com_offset: 0.040
    stiffness: 3900
    ridge_pitch: 0.0035
    ridge_height: 0.0004
    ridge_width: 0.0010
    friction: 0.5
  glass_block:
    description: smooth glass block, centred CoM
    material: glass
    length: 0.120
    width: 0.050
    height: 0.070
    mass: 0.300
    com_offset: 0.0
    stiffness: 8000
    ridge_pitch: 0.0
    ridge_height: 0.0
    ridge_width: 0.0
    friction: 0.35
  metal_bar:
    description: smooth aluminium bar with a steel end
    material: metal
    length: 0.230
    width: 0.040
    height: 0.055
    mass: 0.400
    com_offset: -0.030
    stiffness: 8400
    ridge_pitch: 0.0
    ridge_height: 0.0
    ridge_width: 0.0
    friction: 0.4
  metal_box_knurled:
    description: knurled metal box (F23), CoM nearly centred
    material: metal
    length: 0.160
    width: 0.060
    height: 0.080
    mass: 0.350
    com_offset: -0.003
    stiffness: 8200
    ridge_pitch: 0.0023
    ridge_height: 0.0003
    ridge_width: 0.0005
    friction: 0.45
  glass_ribbed:
    description: ribbed glass block (C55), CoM off centre
    material: glass
    length: 0.200
    width: 0.070
    height: 0.060
    mass: 0.300
    com_offset: 0.020
    stiffness: 7800
    ridge_pitch: 0.0055
    ridge_height: 0.0005
    ridge_width: 0.0015
    friction: 0.4
