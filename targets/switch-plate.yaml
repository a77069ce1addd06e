# A single-toggle switch plate (thesis Fig. 5.1-5.3, Fig. 6.6): an ivory plate 70 x 115 mm
# (reflectance 0.80), raised 6 mm with a 4 mm bevelled rim, on a mid-gray wall (0.22); the
# lever, its slot and its shadow form a dark area 24 x 36 mm (0.10) at the centre.
# Along a row through the toggle (Fig. 5.1's x1..x4): wall -> plate rises ~83 at -35 mm,
# plate -> toggle falls ~134 at -12 mm (the primary edge), toggle -> plate rises ~134 at
# +12 mm, plate -> wall falls ~83 at +35 mm. Under a strong light from one side the plate's
# shadow on the wall makes the outermost edge on the far side stronger and lower in level
# (thesis §6.4.3, §6.5.2, App. D.4): one identifier fails there, so the target carries three,
# for even light, light from the left and light from the right.
name: switch-plate
description: single-toggle switch plate, 70 x 115 mm, dark toggle area 24 x 36 mm
horizontal:
  - min_lines: 4                # even light
    exclusive: true
    edges:
      - direction: falling      # plate -> toggle
        contrast: [85, 185]
      - side: right             # toggle -> plate
        distance: [3, 40]
        direction: rising
        contrast: [85, 185]
        level: [-15, 15]
      - side: left              # wall -> plate, the left rim
        ratio: [0.6, 1.4]
        slack: 3
        direction: rising
        contrast: [40, 92]
        level: [5, 50]
      - side: right             # plate -> wall, the right rim
        ratio: [1.5, 2.5]
        slack: 3
        direction: falling
        contrast: [40, 92]
        level: [5, 50]
  - min_lines: 4                # light from the left: the plate's shadow darkens the wall on
    exclusive: true             # its right, so the right rim's edge is stronger and lower
    edges:
      - direction: falling
        contrast: [85, 185]
      - side: right
        distance: [3, 40]
        direction: rising
        contrast: [85, 185]
        level: [-15, 15]
      - side: left
        ratio: [0.6, 1.4]
        slack: 3
        direction: rising
        contrast: [40, 92]
        level: [5, 50]
      - side: right
        ratio: [1.5, 2.5]
        slack: 3
        direction: falling
        contrast: [88, 135]
        level: [6, 20]
  - min_lines: 4                # light from the right: the shadow lies on the plate's left
    exclusive: true
    edges:
      - direction: falling
        contrast: [85, 185]
      - side: right
        distance: [3, 40]
        direction: rising
        contrast: [85, 185]
        level: [-15, 15]
      - side: left
        ratio: [0.6, 1.4]
        slack: 3
        direction: rising
        contrast: [88, 135]
        level: [6, 20]
      - side: right
        ratio: [1.5, 2.5]
        slack: 3
        direction: falling
        contrast: [40, 92]
        level: [5, 50]
vertical:
  margin: 0.3
  min_lines: 3
  edges:
    - direction: falling        # plate -> toggle, its top
      contrast: [85, 185]
    - side: right               # below: toggle -> plate
      distance: [3, 300]
      direction: rising
      contrast: [85, 185]
      level: [-15, 15]
geometry:
  aspect: [0.3, 1.1]            # toggle 36 mm tall across a 70 mm plate, x1.25 in pixels
anchor: [0.5, 0.5]                # the plate's centre
size: [0.070, 0.036]             # the extent: the plate's width, the toggle's height
