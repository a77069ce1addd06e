# A run of alternating squares of a printed chessboard: white -> black -> white -> black -> white
# along a row, four edges and nothing between them; the same down the columns. A row crosses a
# turned board's squares at spacings that alternate between s/cos and s/sin of the turn, so the
# ratios allow from equal spacing to about 2:1 either way.
name: chess-run
description: four alternating chessboard squares along a row, verified down the columns
horizontal:
  min_lines: 4
  exclusive: true
  edges:
    - direction: falling        # white -> black
      contrast: [40, 255]
    - side: right               # black -> white, one square on
      distance: [8, 80]
      direction: rising
      contrast: [40, 255]
      level: [-30, 30]
    - side: right               # white -> black, two squares on
      ratio: [1.3, 3.2]
      slack: 3
      direction: falling
      contrast: [40, 255]
      level: [-30, 30]
    - side: right               # black -> white, three squares on
      ratio: [2.0, 5.0]
      slack: 3
      direction: rising
      contrast: [40, 255]
      level: [-30, 30]
vertical:
  margin: 0.3
  min_lines: 3
  min_share: 0.1              # columns over a third of a square's width (the run is three wide)
  exclusive: true
  edges:
    - direction: falling
      contrast: [40, 255]
    - side: right
      distance: [8, 80]
      direction: rising
      contrast: [40, 255]
      level: [-30, 30]
    - side: right
      ratio: [1.3, 3.2]
      slack: 3
      direction: falling
      contrast: [40, 255]
      level: [-30, 30]
