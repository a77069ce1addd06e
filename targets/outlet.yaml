# A duplex outlet with two plugs, mounted horizontally (thesis Fig. 6.4, 6.5): an ivory plate
# 160 x 100 mm (0.80), raised 6 mm, with two black plug bodies 36 x 44 mm (0.08) centred at
# +-35 mm, on a mid-gray wall (0.22). The search sequence of Fig. 6.5: the primary edge is the
# left rim of the left plug (-53 mm, plate -> plug falls ~148), the second the plate's left
# outer rim (-80 mm, rises ~83), the third the right rim of the right plug (+53 mm, rises ~148),
# the fourth the plate's right outer rim (+80 mm, falls ~83).
name: outlet
description: duplex outlet with two plugs, plate 160 x 100 mm (thesis Fig. 6.5)
horizontal:
  min_lines: 4
  edges:
    - direction: falling        # plate -> left plug
      contrast: [100, 190]
    - side: left                # wall -> plate, 27 mm to the left
      distance: [2, 40]
      direction: rising
      contrast: [40, 125]
      level: [10, 55]
    - side: right               # right plug -> plate, 106 mm: ratio 3.9
      ratio: [3.1, 4.8]
      slack: 3
      direction: rising
      contrast: [100, 190]
      level: [-25, 25]
    - side: right               # plate -> wall, 133 mm: ratio 4.9
      ratio: [4.0, 6.0]
      slack: 3
      direction: falling
      contrast: [40, 125]
      level: [10, 55]
vertical:
  margin: 0.15
  min_lines: 3
  edges:
    - direction: falling        # plate -> plug, its top
      contrast: [100, 190]
    - side: right               # below: plug -> plate
      distance: [3, 300]
      direction: rising
      contrast: [100, 190]
      level: [-15, 15]
geometry:
  aspect: [0.15, 0.8]           # plugs 44 mm tall across a 160 mm plate, x1.25 in pixels
anchor: [0.5, 0.5]                # the plate's centre
size: [0.160, 0.044]             # the extent: the plate's width, the plugs' height
