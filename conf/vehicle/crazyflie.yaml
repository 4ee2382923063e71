# rotorpy's crazyflie (rotorpy.vehicles.crazyflie_params); params: numbers to change, e.g. vehicle.params.mass=0.6
name: crazyflie
params: {}
