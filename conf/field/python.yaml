# A field of your own (README: "Your own field"): _target_ names a plain Python function
# fn(x, y, z) -> (X_x, X_y, X_z) of your own module, or a class deriving from
# rmp.world.fields.SmoothField. The other keys here (numbers only) are its keyword arguments.
_target_: ???
_partial_: true
