# A field of your own (README: "Your own field"): _target_ names an importable function
# fn(x, y, z) -> (X_x, X_y, X_z), or a class deriving from rmp.fields.SmoothField. With
# _partial_: true the other keys here are passed to it as keyword arguments.
_target_: ???
_partial_: true
