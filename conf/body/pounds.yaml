# The inertia of Section V (from Pounds et al.), gravity removed by feedback (Section IV-B).
inertia: [0.082, 0.0845, 0.1377]
torque_input: moment   # moment: J Omega' = J Omega x Omega + tau (Lee) | acceleration: Omega' = J^-1(J Omega x Omega) + tau
