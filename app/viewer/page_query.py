"""Reading a viser client's page URL query (``?run=ID``, repeated to compare runs) from the server.

viser (1.1.1) tells the server nothing about the page URL: the websocket handshake goes to the
page's path with the query stripped, and no message carries ``location``. It does have two
primitives we combine: a server->client message that runs a line of JavaScript (the mechanism
viser itself uses to ship plotly.js) and a round-trip read of the client's localStorage
(``ClientHandle.local_storage``, keys namespaced by viser). So we ask the page to copy
``location.search`` into a namespaced key and read it back. ``RunJavascriptMessage`` is viser
internal API; if it is missing or the page does not answer in time, ``page_query`` returns an
empty dict and the viewer opens the latest run instead (docs/viewer.md).
"""

from __future__ import annotations

import json
import logging
import uuid
from urllib.parse import parse_qs

import viser

log = logging.getLogger(__name__)

LOCAL_STORAGE_PREFIX = "viser-user:"  # viser's namespace for ClientHandle.local_storage keys


def page_query(client: viser.ClientHandle, *, timeout_s: float = 5.0) -> dict[str, list[str]]:
    """The page URL's query parameters of ``client`` (every value of each, in order: ``?run=A&run=B``
    compares two runs), or {}."""
    key = f"beamsense.query.{uuid.uuid4().hex[:8]}"
    script = (
        f"try {{ localStorage.setItem({json.dumps(LOCAL_STORAGE_PREFIX + key)}, "
        "window.location.search); } catch (e) {}"
    )
    try:
        from viser import _messages  # internal: the JS-running message viser uses for plotly

        client._websock_connection.queue_message(_messages.RunJavascriptMessage(source=script))
        search = client.local_storage.get_item(key, timeout=timeout_s)
        client.local_storage.remove_item(key)
    except Exception as exc:  # no answer: fall back to the latest run
        log.info("could not read client %s page query: %s", client.client_id, exc)
        return {}
    if not search:
        return {}
    return {k: v for k, v in parse_qs(search.lstrip("?")).items() if v}
