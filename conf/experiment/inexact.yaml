# Section V-B: track an integral curve of another field (alt_field), not one of X.
name: inexact
reference_field: alt_field
initial:
  offset: [0.25, -0.05, 0.0]
  attitude: identity
  velocity: zero
  rates: zero
