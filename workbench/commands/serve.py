"""`workbench serve`: start the viser web UI (`workbench.web.app`) and keep it running until Ctrl-C or SIGTERM.

    workbench serve [--host 127.0.0.1] [--port 8080] [--dataset PATH] [--allow-remote] [--token [TOKEN]]
                    [--data-dir DIR ...] [--max-queued-per-tab N] [--max-queued N] [--max-collection-trials N]

It prints the page's address ("workbench serve: open URL"), who can reach it and the limits; on Ctrl-C or SIGTERM
it closes the app (the stage, the worker process, any collection or evaluation subprocess, the server) and prints
"workbench serve: stopped".
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from workbench.core import paths
from workbench.commands.arguments import add_catalog_argument
from workbench.protocol.settings import add_config_argument, trial_config
from workbench.web import access
from workbench.web.app import ServeConfig, WorkbenchApp
from workbench.web.limits import ServeLimits
from workbench.web.trial_worker import DEFAULT_TRIAL_FN
from workbench.web.uploads import UploadSettings
from workbench.web.validation import parse_dataset_path

__all__ = ["configure", "configure_shared_machine", "run", "shared_machine_settings"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench serve`."""
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default 8080; 0: a free port)")
    parser.add_argument("--dataset", default=None, metavar="PATH",
                        help="a dataset (.parquet or .csv) to offer in the Results tab")
    parser.add_argument("--display-hz", type=float, default=30.0, help="scene updates per second (default 30)")
    parser.add_argument("--runs-dir", default=None, metavar="DIR",
                        help="where batch collections are written (default ./runs of the current directory)")
    parser.add_argument("--trial-fn", default=DEFAULT_TRIAL_FN, metavar="MODULE:FUNCTION",
                        help=argparse.SUPPRESS)  # developer option: a custom trial function
    add_catalog_argument(parser)
    add_config_argument(parser)
    configure_shared_machine(parser)


def configure_shared_machine(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench serve` for a shared machine: remote access, the token, data directories, limits."""
    group = parser.add_argument_group("running on a shared machine (docs/web.md)")
    group.add_argument("--allow-remote", action="store_true",
                       help="allow a --host that other machines can reach; the page then asks for an access token")
    group.add_argument("--token", nargs="?", const="", default=None, metavar="TOKEN",
                       help=f"access token every tab must present (alone: generate one; default: ${access.TOKEN_ENV}"
                            ", else generated with --allow-remote, else none)")
    group.add_argument("--data-dir", action="append", default=None, metavar="DIR",
                       help="a directory the browser may read datasets from (repeatable; default: the runs "
                            "directory and the project's data/)")
    defaults = ServeLimits()
    group.add_argument("--max-queued-per-tab", type=int, default=defaults.max_queued_per_tab, metavar="N",
                       help=f"trials one tab may have waiting or running (default {defaults.max_queued_per_tab})")
    group.add_argument("--max-queued", type=int, default=defaults.max_queued, metavar="N",
                       help=f"trials all tabs may have waiting or running (default {defaults.max_queued})")
    group.add_argument("--max-collection-trials", type=int, default=defaults.max_collection_trials, metavar="N",
                       help="the most trials of a collection started from the browser (default "
                            f"{defaults.max_collection_trials})")
    group.add_argument("--allow-upload", action="store_true",
                       help="let the browser add objects from mesh files (stored in <runs dir>/uploaded_objects)")
    group.add_argument("--max-upload-mb", type=float, default=UploadSettings().max_upload_mb, metavar="MB",
                       help=f"largest mesh file the browser may upload (default {UploadSettings().max_upload_mb:g}"
                            " MB)")


def shared_machine_settings(args: argparse.Namespace) -> dict[str, Any]:
    """`ServeConfig` fields from the arguments of `configure_shared_machine`."""
    return {
        "allow_remote": args.allow_remote,
        "token": access.resolve_token(given=args.token, allow_remote=args.allow_remote),
        "data_dirs": tuple(Path(d).expanduser() for d in args.data_dir) if args.data_dir else None,
        "limits": ServeLimits(max_queued_per_tab=args.max_queued_per_tab, max_queued=args.max_queued,
                              max_collection_trials=args.max_collection_trials),
        "uploads": UploadSettings(allowed=args.allow_upload, max_upload_mb=args.max_upload_mb),
    }


def run(args: argparse.Namespace) -> int:
    """Run the server until Ctrl-C or SIGTERM; returns 0 after a clean shutdown."""
    dataset = parse_dataset_path(args.dataset) if args.dataset else None
    config = ServeConfig(host=args.host, port=args.port, dataset=dataset, display_hz=args.display_hz,
                         runs_dir=Path(args.runs_dir) if args.runs_dir else paths.default_runs_dir(),
                         trial_fn=args.trial_fn, trial_config=trial_config(args), **shared_machine_settings(args))
    stop = threading.Event()

    def _terminate(signum: int, frame: Any) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, _terminate) for sig in (signal.SIGINT, signal.SIGTERM)}
    app = WorkbenchApp(config)
    try:
        ready = app.worker.wait_ready()
        if app.worker.fatal:
            print(f"workbench serve: warning: {app.worker.fatal}", file=sys.stderr)
        elif not ready:
            print("workbench serve: warning: the simulation worker is slow to start", file=sys.stderr)
        print(f"workbench serve: open {app.url} (simulation worker pid {app.worker.pid}; Ctrl-C stops the "
              "server)", flush=True)
        _print_access(app)
        while not stop.wait(0.5):
            pass
        print("workbench serve: stopping", flush=True)
    finally:
        app.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print("workbench serve: stopped", flush=True)
    return 0


def _print_access(app: WorkbenchApp) -> None:
    """Say who can reach the page, whether it asks for a token, where the browser may read, and the limits."""
    config = app.config
    print(f"workbench serve: reachable by {access.reach(config.host, app.port)}", flush=True)
    if not access.is_loopback(config.host) and config.host.strip() in access.ALL_INTERFACES:
        import socket

        print(f"workbench serve: from other machines: "
              f"{access.page_url(socket.gethostname(), app.port, config.token)}", flush=True)
    if config.token is None:
        print("workbench serve: no access token (give --token on a shared machine: its other users reach "
              "127.0.0.1 too)", flush=True)
    else:
        print("workbench serve: a tab without the token in its address (or remembered by its browser) gets a "
              "prompt and no controls", flush=True)
    dirs = ", ".join(str(d) for d in config.allowed_dirs())
    print(f"workbench serve: the browser may read datasets in {dirs}", flush=True)
    print(f"workbench serve: {config.limits.describe(markdown=False)}", flush=True)
