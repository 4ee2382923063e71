# The paper's reference (Section V): the integral curve of experiment.reference_field through
# the maze, from reference.p0 (conf/reference/default.yaml). The other kinds fly without walls.
kind: maze
