# rotorpy's multirotor (docs/vehicle.md): rotor thrust limits, motor lag, body and rotor drag,
# flown by rotorpy.simulate at the control rate; rmp's maze checks and metrics as for any flight.
kind: rotorpy
aero: true                 # rotorpy's body and rotor drag
wind: [0.0, 0.0, 0.0]      # constant wind [m/s], world frame
mocap: null                # null: the controller sees the true state | [position, velocity, attitude, rates] noise densities (rotorpy's MotionCapture)
seed: 0                    # the noise's seed: every run of a study sees the same noise
wall: 0.005                # half-thickness of the maze's walls as rotorpy blocks [m]
rtol: 1.0e-3               # rotorpy's RK45 tolerances per control period (its defaults)
atol: 1.0e-6
peer: null                 # null: rmp's law flies | own: rotorpy's SE3Control (Lee et al.) with its gains | matched: with the law's gains matched (controller=euclidean)
