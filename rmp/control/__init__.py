"""The tracking laws (laws: nu, behind a registry) and the shared sampled-data controller
(controller: desired attitude, Omega_d, Lee et al.'s moment, saturation)."""
