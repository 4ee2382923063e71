# rmp's top-level config. Groups are added as the pipeline grows; see docs/.
defaults:
  - metric: reward
  - _self_
