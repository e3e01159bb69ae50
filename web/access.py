"""Who may use a `workbench serve` and what they may read: the bind address, the access token, the data directories.

- The server listens on loopback (127.0.0.0/8, ::1, `localhost`) unless told otherwise; any other address lets
  other machines in, so it needs `--allow-remote`, and then an access token.
- The token is generated at start (or given) and printed in the page's address, `http://host:port/?token=...`,
  as Jupyter does. A tab that does not present it gets a prompt and no controls (`workbench.web.gate`).
- Paths typed in the browser must lie inside one of the server's data directories (`--data-dir`); the check
  comes before anything is said about the file, so a refused path tells nothing about what exists outside.

Nothing here imports viser: the rules are tested without a browser (tests/test_web_access.py).
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import re
import secrets
import socket
from collections.abc import Sequence
from pathlib import Path

from workbench.core import paths
from workbench.core.errors import AccessError

#: Host names that always mean this machine.
LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost", "ip6-loopback"})
#: Addresses that mean every interface of this machine.
ALL_INTERFACES = frozenset({"", "0.0.0.0", "::", "[::]"})
#: A token goes into the URL as it is: URL-safe characters only, long enough not to be guessed.
TOKEN_PATTERN = re.compile(r"[A-Za-z0-9_-]{16,128}")
#: Environment variable read for the token when `--token` has no value on the command line (a command line is
#: visible to every user of the machine in `ps`; the environment of another user's process is not).
TOKEN_ENV = "WORKBENCH_TOKEN"


# ======================================================================================== the bind address


def is_loopback(host: str) -> bool:
    """Whether `host` is reachable from this machine only (a loopback address or name).

    Args:
        host: the interface to listen on, as given to `--host` (an IPv4/IPv6 address or a host name).

    Returns:
        True for 127.0.0.0/8, ::1 and the loopback names; False for any other address or name (a name is not
        resolved: one that is not a loopback name is treated as reachable from elsewhere).
    """
    text = host.strip().lower()
    if text.startswith("[") and text.endswith("]"):
        text = text[1:-1]
    if text in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(text).is_loopback
    except ValueError:
        return False


def check_bind(host: str, *, allow_remote: bool) -> None:
    """Refuse a bind address that other machines can reach unless `--allow-remote` confirms it.

    Raises:
        AccessError: a non-loopback `host` without `allow_remote`.
    """
    if not is_loopback(host) and not allow_remote:
        raise AccessError(f"--host {host!r} lets other machines reach the server; add --allow-remote to allow "
                          "it (the page then asks for an access token), or keep the default 127.0.0.1 and open "
                          "an SSH tunnel (docs/web.md, 'Running on a shared machine')")


def reach(host: str, port: int) -> str:
    """Who can open the page, as a sentence for the server's start-up message.

    Args:
        host: the interface the server listens on.
        port: its TCP port.
    """
    if is_loopback(host):
        return (f"programs on this machine only (every user logged in to it, and browsers elsewhere through an "
                f"SSH tunnel to port {port})")
    if host.strip() in ALL_INTERFACES:
        return (f"anyone who can reach this machine ({socket.gethostname()}) on TCP port {port}, through any of "
                "its network interfaces")
    return f"anyone who can reach {host} on TCP port {port}"


def page_url(host: str, port: int, token: str | None = None) -> str:
    """The address to open: `http://host:port`, with `/?token=...` when the server has a token.

    A server on every interface is shown at 127.0.0.1 (the address that works on this machine).
    """
    shown = "127.0.0.1" if host.strip() in ALL_INTERFACES else host.strip()
    if ":" in shown and not shown.startswith("["):
        shown = f"[{shown}]"  # an IPv6 address in a URL
    url = f"http://{shown}:{port}"
    return f"{url}/?token={token}" if token else url


# ============================================================================================ the token


def new_token() -> str:
    """A fresh access token: 32 URL-safe characters (192 random bits, as many as Jupyter's)."""
    return secrets.token_urlsafe(24)


def check_token(token: str) -> str:
    """An access token given by the operator, checked.

    Raises:
        AccessError: not 16..128 characters of A-Z a-z 0-9 _ - (it goes into the URL unescaped).
    """
    if not TOKEN_PATTERN.fullmatch(token):
        raise AccessError(f"invalid access token: expected 16 to 128 characters from A-Z, a-z, 0-9, '_' and '-' "
                          f"(it is written into the page's address as it is); got {len(token)} characters"
                          + ("" if re.fullmatch(r"[A-Za-z0-9_-]*", token) else " with others among them"))
    return token


def token_matches(presented: str | None, token: str) -> bool:
    """Whether a tab presented the server's token (compared in constant time)."""
    if presented is None:
        return False
    return hmac.compare_digest(presented.strip().encode(), token.encode())


def resolve_token(*, given: str | None, allow_remote: bool, environ: dict[str, str] | None = None) -> str | None:
    """The server's token from the command line: `--token VALUE`, `--token` alone (generate one), the
    `WORKBENCH_TOKEN` environment variable, or generated because of `--allow-remote`; None: no token.

    Args:
        given: the value of `--token` (None: not given; "": given without a value).
        allow_remote: `--allow-remote` was given (a token is then always used).
        environ: the environment (default `os.environ`).
    """
    env = os.environ if environ is None else environ
    if given:
        return check_token(given)
    from_env = env.get(TOKEN_ENV, "").strip()
    if from_env:
        return check_token(from_env)
    if given is not None or allow_remote:
        return new_token()
    return None


# ===================================================================================== the data directories


def default_data_dirs(runs_dir: Path) -> tuple[Path, ...]:
    """Where a browser may read datasets when `--data-dir` is not given: where the server's collections go
    (`./runs` of the directory the server started from, unless `--runs-dir`), and the project's data directory
    (the committed artefacts, read only).

    The one place this default is computed: change it here when the outputs move.
    """
    return (Path(runs_dir), paths.DATA_DIR)


def _real(path: Path) -> Path:
    return Path(os.path.realpath(os.path.expanduser(os.fspath(path))))


def confine(path: Path, roots: Sequence[Path], *, also: Sequence[Path] = ()) -> Path:
    """A browser-typed path, if it lies inside one of the data directories; symlinks and ".." are resolved first.

    Args:
        path: the path (absolute, or already joined to its base).
        roots: the data directories.
        also: single files allowed besides (the dataset the operator named with `--dataset`).

    Returns:
        The resolved path.

    Raises:
        AccessError: outside every data directory (the message names them and the rule; it says nothing about
            whether the path exists).
    """
    real = _real(path)
    for root in roots:
        r = _real(root)
        if real == r or real.is_relative_to(r):
            return real
    if any(real == _real(a) for a in also):
        return real
    where = ", ".join(f"'{_real(r)}'" for r in roots) or "(none)"
    raise AccessError(f"{str(path)!r} is outside the server's data directories ({where}); paths typed in the "
                      "browser must lie inside one of them (the server's --data-dir)")
