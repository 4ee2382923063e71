# rmp's top-level config; docs/experiment.md explains every choice.
defaults:
  - maze: paper
  - field@field: maze           # X: the metric's field and the exact reference's
  - field@alt_field: maze_alt   # the inexact experiment's reference field
  - reference: default
  - experiment: exact
  - metric: reward
  - _self_
