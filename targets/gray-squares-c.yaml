# The 2x2 gray-square pattern turned 90 degrees clockwise (the right-top pattern of thesis
# Fig. 6.2), area c: its top row, which is the original left column, reading Q3 then Q1.
# Mark as in gray-squares-a.yaml. Along that row: card -> Q3 falls ~34 (too weak to count),
# Q3 -> Q1 falls ~118, Q1 -> card rises ~152 one square further. Its left column reads Q3 then
# Q4 downwards: Q3 -> Q4 falls ~82, Q4 -> card rises ~116.
name: gray-squares-c
description: area c of the gray-square pattern turned 90 degrees clockwise (thesis Fig. 6.2)
horizontal:
  min_lines: 4
  exclusive: true
  edges:
    - direction: falling        # Q3 -> Q1
      contrast: [100, 140]
    - side: right               # Q1 -> card
      distance: [6, 70]
      direction: rising
      contrast: [130, 180]
      level: [3, 30]
vertical:
  margin: 1.5
  min_lines: 3
  edges:
    - direction: falling        # Q3 -> Q4
      contrast: [55, 100]
    - side: right               # below: Q4 -> card
      distance: [3, 300]
      direction: rising
      contrast: [90, 145]
      level: [7, 30]
anchor: [0.483, 0.488]            # the card's centre
size: [0.1016, 0.1016]           # the extent: both rows and both columns of squares
