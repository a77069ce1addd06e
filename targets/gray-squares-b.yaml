# The 2x2 gray-square pattern of the thesis (Fig. 6.2), area b: the bottom row Q3|Q4.
# Mark as in gray-squares-a.yaml. Along a row of the bottom squares: card -> Q3 falls only ~34
# levels (too weak to count), Q3 -> Q4 falls ~82, Q4 -> card rises ~116 one square further.
# The vertical identifier checks the column above: card -> Q1 falls ~152, Q1 -> Q3 rises ~118;
# the local area is grown enough (margin 1.8) to reach the pattern's top edge.
name: gray-squares-b
description: area b of the 2x2 gray-square pattern (thesis Fig. 6.2), the row Q3|Q4
horizontal:
  min_lines: 4
  exclusive: true
  edges:
    - direction: falling        # Q3 -> Q4, the middle of the bottom row
      contrast: [55, 100]
    - side: right               # Q4 -> card
      distance: [6, 70]
      direction: rising
      contrast: [90, 145]
      level: [3, 30]
vertical:
  margin: 1.8
  min_lines: 3
  edges:
    - direction: falling        # card -> Q1
      contrast: [110, 200]
    - side: right               # below: Q1 -> Q3
      distance: [3, 300]
      direction: rising
      contrast: [80, 160]
      level: [-30, -5]
geometry:
  aspect: [0.95, 2.6]           # 2 x 2 squares, x1.25 in pixels; taller when seen slanted
anchor: [0.488, 0.503]            # the card's centre: the corner where the four squares meet
size: [0.1016, 0.1016]           # the extent: both rows of squares (the vertical find's top)
