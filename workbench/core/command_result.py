"""The outcome file of `workbench --result PATH COMMAND ...`: what a command did, as JSON, written atomically.

`{"format", "command", "status": "ok" | "error" | "interrupted", "exit_code", "message", "summary"}`; `message` is
the error line the command printed ("" when ok), `summary` what the command returned. The web UI's background jobs
read their outcome from this file (`workbench.web.background`), never from printed text.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from workbench.core.atomic import jsonable, write_json

#: The `format` field of a `--result` file.
RESULT_FORMAT = "workbench-command-result/1"


def write_result(path: str, *, command: str, exit_code: int, status: str, message: str = "",
                 summary: Mapping[str, Any] | None = None) -> None:
    """Write a command's outcome as JSON, atomically (see the module docstring)."""
    write_json({"format": RESULT_FORMAT, "command": command, "status": status, "exit_code": int(exit_code),
                "message": message, "summary": jsonable(dict(summary or {}))}, path)
