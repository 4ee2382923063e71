# Section V-A: track an integral curve of X, the field that defines the metric.
name: exact
reference_field: field
