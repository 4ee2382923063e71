# Section V-B: track an integral curve of another field (alt_field), not one of X.
name: inexact
reference_field: alt_field
