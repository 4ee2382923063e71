# The inexact experiment's reference field (Section V-B): it navigates the maze like X but
# with other parameters, so its integral curve is not one of X. Differences from maze.yaml:
# it starts fast and slows down (alpha < 0), takes sharper gates and a stronger centring,
# and its corridor-2 attracting line sits 6 cm off the centre line.
kind: maze
v0: 0.6
alpha: -0.4
s_bar: 2.35
l: 0.8
gamma: 4.0
sigma: 0.25
gate_width: 0.05
gates:
  - [-1.0, 2.25]
  - [0.0, 1.25]
  - [0.0, 2.0]
offsets: [0.0, 0.06, 0.0]
wave_amplitude: 0.035
wave_omega: 6.283185307179586
wave_phase: 0.7853981633974483
saturation: 0.8
saturation_order: 4
blend: normalized
eps: 1.0e-9
