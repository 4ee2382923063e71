# Section V-A: "We saturate the thrust and body torque inputs with f_max = 10, and tau_max = 100".
f_min: 0.0      # thrust pushes along body e3 only (docs/closed-loop.md)
f_max: 10.0
tau_max: 100.0  # ||tau|| <= tau_max, by scaling tau
