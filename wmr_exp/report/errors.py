"""The report's input error (kept import-light: the CLI reports bad input before loading the rest)."""


class ReportInputError(ValueError):
    """Bad input to the report; ``str(exc)`` is one line naming the file."""
