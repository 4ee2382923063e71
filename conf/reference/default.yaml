# Integral curves (Section V-A): from p0 until the plane through p_end normal to the last
# corridor is crossed. NOTES: the text's p0 = [1/2, 18/10, 1] is a sign typo (figures: y = -1.8).
p0: [0.5, -1.8, 1.0]
p_end: [-0.75, 1.25, 1.0]
end_radius: 0.1         # the crossing must lie this close to p_end [m]
t_max: 60.0             # give up after this long [s]
rtol: 1.0e-12           # DOP853 tolerances
atol: 1.0e-12
csv_dt: 0.01            # sampling of trajectory.csv [s]
quiver_step: 0.125      # grid spacing of vector_field.csv at z = quiver_z [m]
quiver_z: 1.0
