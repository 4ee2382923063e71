# Studies beyond the paper (docs/studies.md). Axes in Hydra's sweep syntax.
lam:                  # rmp study lambda
  curve: range(0, 5.25, 0.25)    # lambda at each experiment's configured gains (0: the Euclidean law)
  joint: 0, 1, 2, 3, 4, 5        # lambda axis swept jointly with sweep.grid ('' skips the joint sweep)
  chunk_size: 11                 # lambdas per batched simulation along the curve at fixed gains
