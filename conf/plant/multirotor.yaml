# rotorpy's multirotor model in rmp's own engines (docs/vehicle.md): rotor speeds with motor lag,
# allocation and speed limits, body and rotor drag, wind; flown by sim.engine (jax or numpy).
# Its oracle is plant=rotorpy (the same vehicle through rotorpy.simulate).
kind: multirotor
aero: true                 # rotorpy's body and rotor drag, translational lift, flapping
wind: [0.0, 0.0, 0.0]      # constant wind [m/s], world frame
