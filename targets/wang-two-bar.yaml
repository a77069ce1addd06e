# Wang's two-bar target (thesis §2.2.1, Fig. 2.2), 5 x 7 in: a white card 127 x 178 mm (0.85)
# with two black bars (0.08) 25.4 mm wide and 152 mm tall, 25.4 mm apart, so that a row reads
# black, white, black of equal length. Edges along a row: card -> bar falls ~152 at -38.1 mm,
# bar -> card rises at -12.7 mm (primary), card -> bar falls at +12.7 mm, bar -> card rises at
# +38.1 mm. Exclusive: nothing may lie between the bars' outer edges.
name: wang-two-bar
description: Wang's two-bar target, black-white-black of equal widths, 5 x 7 in
horizontal:
  min_lines: 4
  exclusive: true
  edges:
    - direction: rising         # right edge of the left bar
      contrast: [105, 190]
    - side: right               # left edge of the right bar, one bar width
      distance: [3, 40]
      direction: falling
      contrast: [105, 190]
      level: [-15, 15]
    - side: left                # left edge of the left bar: ratio 1
      ratio: [0.75, 1.3]
      slack: 3
      direction: falling
      contrast: [105, 190]
      level: [-15, 15]
    - side: right               # right edge of the right bar: ratio 2
      ratio: [1.6, 2.5]
      slack: 3
      direction: rising
      contrast: [105, 190]
      level: [-15, 15]
geometry:
  aspect: [1.5, 4.5]            # bars 152 mm tall over 76 mm, x1.25 for the thesis's pixels
vertical:
  - margin: 0.5
    min_lines: 3
    edges:
      - direction: falling      # card -> bar, the top of a bar (13 mm below the card's edge)
        contrast: [60, 190]
      - side: right             # below: bar -> card
        distance: [3, 600]
        direction: rising
        contrast: [60, 190]
        level: [-35, 35]
  - margin: 0.5                 # rolled beyond atan(25.4 / 152) = 9.5 degrees no column
    min_lines: 3                # crosses both ends of a bar: the card's top and bottom edges,
    edges:                      # which columns near its middle cross to atan(127 / 178) = 35°
      - direction: rising       # wall -> card, the card's top edge
        contrast: [25, 130]
      - side: right             # below: card -> wall, the card's bottom edge, 178 mm further
        distance: [6, 900]
        direction: falling
        contrast: [25, 130]
        level: [-35, 35]
anchor: [0.5, 0.5]                # the card's centre
size: [0.127, 0.178]             # the extent: the card (the vertical find reads its top, bottom)
