"""Exceptions that carry a message meant for the user."""


class ConfigError(ValueError):
    """An invalid parameter: the message names it, its value and the valid range.

    The CLI prints it as one line and exits with code 2.
    """
