# Section V-A: track an integral curve of X, the field that defines the metric.
name: exact
reference_field: field
initial:
  offset: [0.25, -0.05, 0.0]   # q0 = p0 + [1/4, -5/100, 0] (Section V-A)
  attitude: identity           # identity | heading (level, R_d's heading at hover: b1 = -e2) | desired (R_d at t = 0)
  velocity: zero               # zero | reference (p'(0) = p_d'(0))
  rates: zero                  # zero | desired (Omega_d at t = 0)
