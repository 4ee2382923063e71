# Lee et al.'s geometric tracking law: nu = u_f (eq. old-control-rewrite), Section V's "Euclidean".
name: euclidean
omega_d: finite_difference   # finite_difference | analytic (Lee's chain rule; Euclidean only)
