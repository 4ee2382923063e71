# The reward metric g_lambda = g - lam^2 X (x) X / (1 + lam^2 |X|^2), eq. g-lambda.
lam: 1.0        # lambda >= 0; the paper fixes 1 (Section V)
tensor: exact   # exact | as_printed  (docs/erratum.md)
