"""The one exception type for bad user input, so the CLI can answer it with exit code 2."""


class GlfdInputError(ValueError):
    """Bad input from a user file or argument; the message names the file, line or field."""
