# rmp compare: the paired ablation (docs/compare.md). The same gains flown with the
# preconditioner at each lambda and without it (lambda = 0, always flown: the Euclidean law).
lams: [0.5, 1, 2, 5, 10]        # lambda > 0; the law's own controller.lam is always added
tensors: [exact, as_printed]    # the corrected and the printed difference tensor (docs/erratum.md)
gain_sets: [euclidean, preconditioned]   # whose gains: each law's configured (the paper's) for the experiment | configured: cfg.gains with your overrides
band: paired                    # paired: the difference's own numerical error, from both flights at refine x the control rate (and the same sign at both rates) | sum: the sum of both flights' errors | fixed: the tie band below (the earlier release's)
refine: 4                       # the finer rate's factor for the measured bands (2000 Hz against 500 Hz)
tie:                            # band=fixed: |a - b| <= max(absolute, relative * max(a, b)) is a tie
  position: 0.001               # [m]
  velocity: 0.01                # [m/s]
  relative: 0.1                 # (effort: the relative part only)
practical: 0.01                 # a difference beyond its band but within this share of the larger value is real but negligible (never better or worse in the verdict); 0: none
transient_tol: 0.01             # the transient ends when the lambda = 0 flight's ||e_q|| first falls below this [m]
fit_window: [2.0, 5.0]          # [s]: where the decay rate of log||e_q|| is fitted
