"""The one exception class for bad input; every layer may import it (it imports nothing of maple-rl)."""


class UserError(ValueError):
    """Bad input from the user (a config field or value, a task name, a file): a message saying what to fix.

    The CLI prints it as one line, `maple-rl: error: <message>`, and exits with status 2; any other
    exception is a bug and keeps its traceback. A ValueError, so callers of the Python API that catch
    ValueError keep working.
    """
