# A recorded or planned path: a CSV with columns t, x, y, z (and yaw, optional), t increasing,
# at least 8 rows; the spline of degree 7 through them (docs/trajectories.md).
kind: csv
path: ???                 # the file, relative to the working directory
