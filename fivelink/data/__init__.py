"""Data shipped with the package: the gait library (``gaits/``)."""
