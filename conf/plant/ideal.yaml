# The paper's rigid body (Section IV-B), flown by rmp's engines (sim.engine).
kind: ideal
