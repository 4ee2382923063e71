# rotorpy's hummingbird (rotorpy.vehicles.hummingbird_params); params: numbers to change, e.g. vehicle.params.mass=0.6
name: hummingbird
params: {}
