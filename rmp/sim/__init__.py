"""The closed loop: the body's equations of motion and integrators (dynamics), the engines
(engine: batched RKMK4 and the scipy oracle) and their outcome as arrays (result)."""
