"""From overrides to objects: Hydra composition (compose), the config schema (schema) and
building library objects and flights from a config (build). The only code that reads a config."""
