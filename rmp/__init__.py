"""rmp: Riemannian metric preconditioning of trajectory-tracking controllers."""

__version__ = "0.2.0"
