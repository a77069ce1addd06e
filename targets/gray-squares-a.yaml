# The 2x2 gray-square pattern of the thesis (Fig. 3.2 f, Fig. 6.2), area a: the top row.
# Mark: a white card 152.4 x 152.4 mm (reflectance 0.85) carrying four 2-inch (50.8 mm) squares:
#   Q1 top-left 0.08 (black)      Q2 top-right 0.26 (dark gray)
#   Q3 bottom-left 0.50 (gray)    Q4 bottom-right 0.14 (near black)
# Along a row of the top squares: card -> Q1 falls by ~152 log levels, Q1 -> Q2 rises ~76,
# Q2 -> card rises ~76, at equal spacing (one square). Columns through Q1: card -> Q1 falls
# ~152, Q1 -> Q3 rises ~118.
name: gray-squares-a
description: area a of the 2x2 gray-square pattern (thesis Fig. 6.2), the row Q1|Q2
horizontal:
  step: 1
  min_lines: 4
  exclusive: true
  edges:
    - direction: falling        # card -> Q1, the left edge of the top row
      contrast: [110, 200]
    - side: right               # Q1 -> Q2, one square to the right
      distance: [6, 70]
      direction: rising
      contrast: [45, 110]
      level: [-65, -15]
    - side: right               # Q2 -> card, two squares to the right
      ratio: [1.7, 2.3]
      slack: 3
      direction: rising
      contrast: [45, 110]
      level: [15, 65]
vertical:
  margin: 0.3
  min_lines: 3
  edges:
    - direction: falling        # card -> Q1, the top edge
      contrast: [110, 200]
    - side: right               # below: Q1 -> Q3
      distance: [3, 300]
      direction: rising
      contrast: [80, 160]
      level: [-30, -5]
anchor: [0.493, 1.012]            # the card's centre: the middle of the bottom of the top row
size: [0.1016, 0.0508]           # the extent: the top row of squares, two squares wide
