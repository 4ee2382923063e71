# X: the maze field of Section V-A. It defines the reward metric (mu = lam X) and, in the
# `exact` experiment, the reference. Arc lengths in metres along maze.centre_line.
kind: maze
v0: 0.5                 # base tangential speed [m/s]
alpha: 0.2              # v(S) = v0 (1 + alpha tanh((S - s_bar)/l)): 0.4 .. 0.6 m/s
s_bar: 2.35             # the middle of the centre line
l: 1.0
gamma: 2.0              # transverse centring gain [1/s]
sigma: 0.3              # width of the Gaussian weight exp(-rho^2/sigma^2) [m]
gate_width: 0.08        # width of the logistic gates [m]
gates:                  # (s_min, s_max) of each corridor, local arc length [m]
  - [-1.0, 2.25]
  - [0.0, 1.25]
  - [0.0, 2.0]
offsets: [0.0, 0.0, 0.0]  # shift of each corridor's attracting line along its normal [m]
wave_amplitude: 0.035   # A (Section V-A)
wave_omega: 6.283185307179586   # omega [rad/m]: one period per metre of arc length
wave_phase: 0.7853981633974483  # psi = pi/4 (Section V-A)
saturation: 0.8         # |X| < saturation [m/s]
saturation_order: 4     # X = F / (1 + (|F|/saturation)^order)^(1/order)
blend: normalized       # normalized: sum w_i F_i / (eps + sum w_i); sum: sum w_i F_i
eps: 1.0e-9
