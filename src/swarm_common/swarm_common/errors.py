"""Errors that name what was wrong."""


class ConfigError(ValueError):
    """A parameter or scenario value that cannot be used; the message names it and the range."""


class BadMessage(ValueError):
    """A received message that must be dropped; the message names the source and the field."""
