"""Errors raised by the middleware layer itself."""

from hlwnet_ros.errors import HlwnetError


class MiddlewareError(HlwnetError):
    """A DDS operation failed (write timed out, entity could not be created, ...)."""

    exit_code = 1
