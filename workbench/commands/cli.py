"""The `workbench` command line: one subcommand per job, each implemented in the module it belongs to.

Each command is a module of this package, `workbench.commands.<name>`, with `configure(parser)` and
`run(args) -> int | dict`: its arguments and its printing; the library modules it calls parse and print nothing. Modules are imported
only for the command that runs, so `workbench objects` does not pay for PyBullet or scikit-learn.
User errors (`WorkbenchError`) print one line and exit with status 2; no traceback.

`workbench --result PATH COMMAND ...` also writes the command's outcome as JSON, atomically, whatever happens
short of being killed (`RESULT_FORMAT`): `{"format", "command", "status": "ok" | "error" | "interrupted",
"exit_code", "message", "summary"}`; `message` is the error line the command printed ("" when ok). A runner returns its exit status, or a dict that summarises what it did (exit status 0), which
becomes `summary`. The web UI's background jobs read their outcome from this file, not from printed text.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Mapping
from typing import Any

from workbench import __version__
from workbench.core.command_result import RESULT_FORMAT, write_result
from workbench.core.errors import WorkbenchError

__all__ = ["COMMANDS", "RESULT_FORMAT", "main", "write_result"]

#: name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "objects": ("workbench.commands.objects", "print the object catalog; `objects add` adds an object from a mesh"),
    "config": ("workbench.commands.config", "print the trial settings (defaults, or a --config file's) as TOML"),
    "trial": ("workbench.commands.trial", "run one exploratory trial and print its summary"),
    "demonstrate": ("workbench.commands.demonstrate", "collect stable-grasp demonstrations and fit the GMM"),
    "collect": ("workbench.commands.collect", "collect a dataset of trials (parallel, resumable)"),
    "evaluate": ("workbench.commands.evaluate", "run the recognition experiments on a dataset"),
    "analyze": ("workbench.commands.analyze", "measure the mechanism: spreads, squeeze, taxels, outcomes, wrap rank"),
    "ablate": ("workbench.commands.ablate", "ablations: stabilizer layers, sensor noise, classifiers, placement spread"),
    "reproduce": ("workbench.commands.reproduce", "collect and evaluate the whole paper in one command"),
    "replicate": ("workbench.commands.replicate", "the stabilized-vs-benchmark comparison over K independent "
                                                  "collections"),
    "bench": ("workbench.commands.bench", "print speed figures"),
    "serve": ("workbench.commands.serve", "start the viser web UI"),
}

def _top_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="workbench",
        description="tactile workbench: simulated iCub in-hand haptic object recognition",
        epilog="commands:\n" + "\n".join(f"  {n:<12} {h}" for n, (_, h) in COMMANDS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}",
                        help="print the package version and exit")
    parser.add_argument("--result", metavar="PATH",
                        help="also write the command's outcome (status, exit code, message, summary) as JSON")
    parser.add_argument("command", choices=list(COMMANDS), metavar="COMMAND",
                        help="one of the commands below; `workbench COMMAND --help` for its options")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    result: str | None = None
    if argv and (argv[0] == "--result" or argv[0].startswith("--result=")):
        _, _, value = argv[0].partition("=")
        if not value:
            if len(argv) < 2:
                top.error("--result expects a PATH")
            value, argv = argv[1], argv[1:]
        result, argv = value, argv[1:]
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0 if argv else 2
    if argv[0] == "--version":
        print(f"workbench {__version__}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        top.error(f"unknown command {name!r}; choose from {', '.join(COMMANDS)}")
    module_name, help_text = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"workbench {name}", description=help_text)
    module.configure(parser)
    if result is not None:
        usage_error = parser.error

        def error(message: str) -> Any:  # the outcome file says why too, then argparse exits with status 2
            write_result(result, command=name, exit_code=2, status="error",
                         message=f"workbench {name}: error: {message}")
            usage_error(message)

        parser.error = error  # type: ignore[method-assign]
    args = parser.parse_args(rest)

    def outcome(exit_code: int, status: str, message: str = "", summary: Mapping[str, Any] | None = None) -> int:
        if result is not None:
            write_result(result, command=name, exit_code=exit_code, status=status, message=message, summary=summary)
        return exit_code

    try:
        returned = module.run(args)
    except WorkbenchError as exc:
        line = f"workbench {name}: error: {exc}"
        print(line, file=sys.stderr)
        return outcome(2, "error", line)
    except KeyboardInterrupt:
        line = f"workbench {name}: interrupted"
        print(line, file=sys.stderr)
        return outcome(130, "interrupted", line)
    except Exception as exc:
        outcome(1, "error", f"{type(exc).__name__}: {exc}")  # the last line of its traceback
        raise  # a bug: its traceback, as before
    if isinstance(returned, Mapping):
        return outcome(0, "ok", summary=returned)
    code = int(returned or 0)
    return outcome(code, "ok" if code == 0 else "error",
                   "" if code == 0 else f"workbench {name} exited with status {code}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
