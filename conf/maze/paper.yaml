# The maze of Section V: 0 <= z <= 2 and six vertical walls P[a, b] (xy segments x0 y0 x1 y1).
z_min: 0.0
z_max: 2.0
walls:
  - [0.0, -2.0, 0.0, 0.0]
  - [1.0, -2.0, 1.0, 0.5]
  - [1.0, 0.5, -0.5, 0.5]
  - [-0.5, 0.5, -0.5, 1.5]
  - [0.0, 0.0, -1.0, 0.0]
  - [-1.0, 0.0, -1.0, 1.5]
# Corridor centre lines x = 1/2 (+y), y = 1/4 (-x), x = -3/4 (+y), from the entrance at
# y = -2 to the exit at y = 3/2; the arc length S of the fields is measured along it.
centre_line:
  - [0.5, -2.0]
  - [0.5, 0.25]
  - [-0.75, 0.25]
  - [-0.75, 1.5]
# Free rectangle of each corridor (x_min, x_max, y_min, y_max); their union is the maze.
boxes:
  - [0.0, 1.0, -2.0, 0.5]
  - [-1.0, 1.0, 0.0, 0.5]
  - [-1.0, -0.5, 0.0, 1.5]
