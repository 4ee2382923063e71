"""The configuration: Hydra's composition of the packaged conf/ (compose), the typed schema
(schema), every check of a value, once (validate), and the typed config as data (values).
The only code that sees Hydra's and OmegaConf's nodes; every layer above receives the typed,
checked config."""
