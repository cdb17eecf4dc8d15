"""User-facing errors: every bad input names its file and the line and column, or the field."""

from __future__ import annotations

#: The exit codes of ``ppp-jax`` and the sweep app (a contract, docs/cli.md): 0 solved / valid,
#: 1 no plan / invalid, 2 bad input.
EXIT_OK, EXIT_NO, EXIT_BAD_INPUT = 0, 1, 2
#: The sweep app (``experiments/sweep.py``): it ran, but its records hold error rows.
EXIT_ERROR_ROWS = 3


class InputError(Exception):
    """A user mistake in an input file or argument: reported in one line, exit code 2, no traceback.

    ``str()`` is ``source:line:col: message`` for text positions (1-based), or
    ``source: field F: message`` for structured (JSON) fields.
    """

    def __init__(
        self,
        message: str,
        source: str = "<input>",
        line: int | None = None,
        col: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.line = line
        self.col = col
        self.field = field
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.source
        if self.line is not None:
            where += f":{self.line}"
            if self.col is not None:
                where += f":{self.col}"
        if self.field is not None:
            return f"{where}: field {self.field}: {self.message}"
        return f"{where}: {self.message}"
