# The top-left corner of a wood-framed blackboard (thesis Fig. 6.7): a black board 1.12 x 0.82 m
# (reflectance 0.06) in a 40 mm dark wooden frame (0.20), on a white wall (0.80). Along a row:
# wall -> frame falls ~89, frame -> board falls ~77 one frame width further, the second edge
# ~83 levels lower in level.
# The vertical identifier finds the same sequence down the columns of the local area: the top
# frame near the corner. A detection's box is the left frame strip that the rows found.
name: blackboard-corner
description: top-left corner of a wood-framed blackboard (horizontal and vertical identifiers)
horizontal:
  min_lines: 10
  exclusive: true
  edges:
    - direction: falling        # wall -> frame
      contrast: [50, 125]
    - side: right               # frame -> board
      distance: [2, 60]
      direction: falling
      contrast: [50, 125]
      level: [-115, -55]
vertical:
  margin: 1.5
  min_lines: 3
  edges:
    - direction: falling        # wall -> frame, the top edge
      contrast: [50, 125]
    - side: right               # below: frame -> board
      distance: [2, 100]
      direction: falling
      contrast: [50, 125]
      level: [-115, -55]
anchor: [0.0, 0.0]                # the board's top-left outer corner
# The extent spans the frame's top outer edge to the board's bottom edge (0.86 m), and the
# columns of the local area over the top frame (about 0.108 m).
size: [0.108, 0.86]
