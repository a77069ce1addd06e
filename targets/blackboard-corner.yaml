# The top-left corner of a wood-framed blackboard (thesis Fig. 6.7): a black board (0.08) in a
# 40 mm wooden frame (0.25), on a white wall (0.80). Along a row: wall -> frame falls ~75,
# frame -> board falls ~73 one frame width further, the second edge ~74 levels lower in level.
# The vertical identifier finds the same sequence down the columns of the local area: the top
# frame near the corner. A detection's box is the left frame strip that the rows found.
name: blackboard-corner
description: top-left corner of a wood-framed blackboard (horizontal and vertical identifiers)
horizontal:
  min_lines: 10
  edges:
    - direction: falling        # wall -> frame
      contrast: [45, 115]
    - side: right               # frame -> board
      distance: [2, 100]
      direction: falling
      contrast: [45, 115]
      level: [-105, -45]
vertical:
  margin: 0.5
  min_lines: 3
  edges:
    - direction: falling        # wall -> frame, the top edge
      contrast: [45, 115]
    - side: right               # below: frame -> board
      distance: [2, 100]
      direction: falling
      contrast: [45, 115]
      level: [-105, -45]
