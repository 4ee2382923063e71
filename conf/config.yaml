# rmp's top-level config; docs/experiment.md and docs/closed-loop.md explain every choice.
defaults:
  - rmp_schema                  # the structured schema (rmp/config/schema.py): unknown keys and wrong types are refused
  - maze: paper
  - field@field: maze           # X: the metric's field and the exact reference's
  - field@alt_field: maze_alt   # the inexact experiment's reference field
  - reference: default
  - experiment: exact
  - controller: euclidean
  - gains: ${experiment}_${controller}   # the paper's gains for this experiment and law
  - saturation: paper
  - body: pounds
  - sim: default
  - sweep: paper
  - study: default
  - diagnose: default
  - compare: default
  - tune: default
  - _self_
