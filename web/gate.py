"""The access-token gate in front of every tab: a tab that does not present the server's token gets a prompt
and nothing else (no controls, no scene, no trial it could watch).

viser builds each tab's GUI in the server's on-connect callback, so the gate lives there (`WorkbenchApp`). How
a tab presents the token:

- In the address, `http://host:port/?token=...`, as Jupyter prints it. viser's page opens its websocket at the
  page's address *without* the query string (viser 1.1, client/src/App.tsx, `getDefaultServerFromUrl`), and
  `ClientHandle` exposes neither the page's URL nor the HTTP request. So the server sends the new tab a few lines
  of JavaScript that move `?token=` from the address bar into the browser's localStorage, then reads that entry
  back with viser's public `client.local_storage.get_item`. The token leaves the address bar (it is not shown
  on a shared screen, nor kept in the history with the page) and the browser remembers it for the next visit.
- Typed into the prompt; when it is right the browser remembers it the same way.

viser has no public per-tab call to run JavaScript: `run_javascript` sends the `RunJavascriptMessage` that viser
itself uses to load plotly.js, on this tab's connection only. The browser test checks the whole path.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser
from viser import _messages

from workbench.web.access import token_matches

#: The localStorage entry holding the token (viser's `client.local_storage` namespaces it in the browser).
TOKEN_KEY = "workbench-token"
#: The prefix viser's client puts before the keys of `client.local_storage` (viser 1.1,
#: client/src/MessageHandler.tsx, LOCAL_STORAGE_PREFIX); the JavaScript below writes the same entry.
VISER_STORAGE_PREFIX = "viser-user:"
#: How long a new tab has to answer the server's read of its localStorage (s).
READ_TIMEOUT_S = 10.0

#: Moves `?token=` from the address into localStorage and out of the address bar.
ADOPT_URL_TOKEN_JS = """
try {
  const params = new URLSearchParams(window.location.search);
  const token = params.get("token");
  if (token !== null) {
    window.localStorage.setItem(%(key)s, token);
    params.delete("token");
    const rest = params.toString();
    window.history.replaceState(null, document.title,
      window.location.pathname + (rest ? "?" + rest : "") + window.location.hash);
  }
} catch (e) { console.error("workbench: could not keep the access token", e); }
""" % {"key": repr(VISER_STORAGE_PREFIX + TOKEN_KEY)}


def run_javascript(client: viser.ClientHandle, source: str) -> None:
    """Run JavaScript in one tab (viser's own plotly loader message, on this client's connection)."""
    client._websock_connection.queue_message(_messages.RunJavascriptMessage(source=source))


def presented_token(client: viser.ClientHandle, *, timeout_s: float = READ_TIMEOUT_S) -> str | None:
    """The token a new tab presents (from its address or remembered by its browser); None if none.

    Blocks up to `timeout_s` for the browser's answer; call it from a callback thread, not the event loop.
    """
    run_javascript(client, ADOPT_URL_TOKEN_JS)
    try:
        value = client.local_storage.get_item(TOKEN_KEY, timeout=timeout_s)
    except (RuntimeError, TimeoutError):  # closed, or its browser blocks localStorage: it gets the prompt
        return None
    return value or None


class TokenPrompt:
    """The prompt of a tab that has not presented the token: what the server is, a token field, Unlock.

    Args:
        client: the locked tab.
        token: the server's token.
        on_unlock: called (in a callback thread) with the client once it typed the right token; the prompt is
            removed before.
        log: receives one line per refused attempt (the server's console).
        remembered_wrong: the browser presented a token that is not this server's (an old one).
    """

    def __init__(self, client: viser.ClientHandle, token: str, *, on_unlock: Callable[[viser.ClientHandle], None],
                 log: Callable[[str], None], remembered_wrong: bool = False):
        self.client = client
        self._token = token
        self._on_unlock = on_unlock
        self._log = log
        self._lock = threading.Lock()
        self._open = True
        self.attempts = 0
        gui = client.gui
        gui.configure_theme(control_width="large", show_share_button=False, brand_color=(40, 90, 160))
        self._handles: list[object] = [
            gui.add_markdown("**Tactile workbench**: this server asks for its **access token**. Open the address "
                             "that `workbench serve` printed (it ends in `/?token=...`), or paste the token below."),
        ]
        self.token_text = gui.add_text("access token", "", hint="printed by workbench serve at start")
        self.unlock_button = gui.add_button("Unlock", icon=viser.Icon.LOCK_OPEN)
        self.status_md = gui.add_markdown("⚠ The token this browser remembered is not this server's (it may "
                                          "have restarted with a new one)." if remembered_wrong else "")
        self._handles += [self.token_text, self.unlock_button, self.status_md]
        self.unlock_button.on_click(lambda event: self.try_unlock(self.token_text.value))

    def try_unlock(self, value: str) -> bool:
        """Check a typed token; unlock the tab if it is the server's."""
        with self._lock:
            if not self._open:
                return True
            if not token_matches(value, self._token):
                self.attempts += 1
                self.status_md.content = "⚠ **Refused:** that is not this server's access token."
                self._log(f"tab {self.client.client_id} typed a wrong access token (attempt {self.attempts})")
                return False
            self._open = False
        self.client.local_storage.set_item(TOKEN_KEY, value.strip())
        for handle in self._handles:
            handle.remove()  # type: ignore[attr-defined]
        self._on_unlock(self.client)
        return True
