"""The plant FMU's errors (``fmu_plant``): a ``ModelError`` the rig wraps into its own error type."""

from device_models.errors import ModelError


class FmuError(ModelError):
    """A plant FMU that cannot be loaded or mapped, or that failed at a step (the message names it)."""
