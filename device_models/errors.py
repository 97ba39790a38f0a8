"""Errors of the device models: plain ValueErrors that the rig wraps into its own error type."""


class ModelError(ValueError):
    """A device model's parameters or inputs are unusable."""


class TrackError(ModelError):
    """A track description that cannot be built into a track."""
