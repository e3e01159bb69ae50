"""The data layer: the trial-function contract, the dataset's schema, its parts and manifest, the collection and
its backends (worker processes, Ray)."""
