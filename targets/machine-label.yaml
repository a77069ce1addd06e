# A machine label (thesis Fig. 6.8, §7.1.2): a white label 100 x 60 mm (0.85) on a dark machine
# panel (0.12), with a black logo square 25 x 25 mm (0.08) from 30 mm to 5 mm left of the
# label's centre. Along a row through the logo: panel -> label rises ~126 at -50 mm,
# label -> logo falls ~152 at -30 mm (primary), logo -> label rises ~152 at -5 mm,
# label -> panel falls ~126 at +50 mm. Columns: panel -> label rises ~126 at the top edge,
# label -> panel falls at the bottom. The geometry checks the label's height over width
# (in pixels: the thesis camera's pixels are 1.25 times taller than wide in angle).
name: machine-label
description: machine label 100 x 60 mm with a 25 mm logo square, on a dark panel
horizontal:
  min_lines: 4
  exclusive: true
  edges:
    - direction: falling        # label -> logo
      contrast: [105, 190]
    - side: right               # logo -> label, 25 mm
      distance: [3, 40]
      direction: rising
      contrast: [105, 190]
      level: [-15, 15]
    - side: left                # panel -> label, 20 mm: ratio 0.8
      ratio: [0.6, 1.0]
      slack: 3
      direction: rising
      contrast: [80, 165]
      level: [-5, 35]
    - side: right               # label -> panel, 80 mm: ratio 3.2
      ratio: [2.7, 3.7]
      slack: 3
      direction: falling
      contrast: [80, 165]
      level: [-5, 35]
vertical:
  margin: 0.3
  min_lines: 3
  edges:
    - direction: rising         # panel -> label, the top edge
      contrast: [80, 165]
    - side: right               # below: label -> logo or label -> panel
      distance: [3, 400]
      direction: falling
      contrast: [80, 190]
      level: [-20, 15]
geometry:
  aspect: [0.4, 1.2]
anchor: [0.5, 0.5]                # the label's centre
size: [0.100, 0.060]             # the extent: the white label
