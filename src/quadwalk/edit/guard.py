"""Who may talk to the editor: the Host, Origin, content-type and token checks.

The editor serves the user's own files on a port of their machine, so any web
page they visit can try to reach it. Three attacks are closed here, as Jupyter
closes them:

* **DNS rebinding.** A page on ``evil.example`` whose name is re-pointed to
  127.0.0.1 is same-origin with the editor as far as the browser knows; only
  the ``Host`` header tells. Requests whose host is not one of the loopback
  names, the name the server was told to listen on, or one allowed by
  ``--allow-host`` get 403. Listening on every interface (``--host 0.0.0.0``)
  also admits IP literals: a rebinding page always sends a *name*.
* **Cross-site requests.** A foreign page may send a "simple" ``POST`` (no
  preflight) with ``Content-Type: text/plain``. State-changing methods are
  refused (403) when the browser says the request is cross-origin (``Origin``
  other than the server's own, or ``Sec-Fetch-Site`` other than
  ``same-origin``/``none``), and the JSON endpoints refuse bodies that are not
  ``application/json`` (415), which a foreign page cannot send without a
  preflight that this server never grants. ``POST /api/rig`` takes a .glb's
  bytes instead (:data:`UPLOAD_TYPES`): neither type is one a page may send
  without a preflight either.
* **Other users and other machines.** With a token (``quadwalk edit`` makes
  one and prints it in the URL, as Jupyter does), every request but the
  page's static files needs it: ``?token=`` once (the answer sets an
  HttpOnly, SameSite=Strict cookie for this port), then the cookie, or an
  ``Authorization: token …`` header for scripts.

The checks are a plain ASGI middleware, so they run before routing, body
parsing and every endpoint, and their refusals have the API's error body.
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import secrets
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

from quadwalk.edit.limits import RIG_CONTENT_TYPES

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: Host names a browser on this machine uses to reach a loopback server.
LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})
#: Methods that change something: these must come from the editor's own page.
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
#: Paths anyone who can reach the server may fetch without the token: the page's code.
PUBLIC_PREFIXES = ("/static/",)
WILDCARD = "*"
#: The endpoints whose body is not JSON, and the content types each takes.
UPLOAD_TYPES: dict[str, tuple[str, ...]] = {"/api/rig": RIG_CONTENT_TYPES}


def new_token() -> str:
    """A fresh random token for the editor's URL (32 bytes, URL-safe)."""
    return secrets.token_urlsafe(32)


def host_name(host_header: str) -> str:
    """The name part of a ``Host`` header, lower case: ``[::1]:8000`` -> ``::1``."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1:].split("]", 1)[0]
    if h.count(":") == 1:
        return h.rsplit(":", 1)[0]
    return h


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class AccessPolicy:
    """What the editor accepts.

    Parameters
    ----------
    hosts : frozenset of str
        Host names (lower case, no port, IPv6 without brackets) accepted in
        ``Host``; ``"*"`` accepts any.
    any_ip : bool
        Also accept any IP literal (the server listens on every interface).
    token : str or None
        Required on every request but static files; None: no token.
    """

    hosts: frozenset[str] = LOOPBACK_HOSTS
    any_ip: bool = False
    token: str | None = None

    @classmethod
    def for_listen(
        cls, listen_host: str, allow_hosts: Iterable[str] = (), token: str | None = None
    ) -> AccessPolicy:
        """The policy of a server bound to ``listen_host`` (``--host``) with ``--allow-host``."""
        everywhere = listen_host in ("0.0.0.0", "::", "")
        names = {host_name(h) if h != WILDCARD else h for h in allow_hosts}
        if not everywhere:
            names.add(host_name(listen_host))
        return cls(frozenset(LOOPBACK_HOSTS | names), everywhere, token)

    def host_allowed(self, host_header: str | None) -> bool:
        if WILDCARD in self.hosts:
            return True
        if not host_header:
            return False
        name = host_name(host_header)
        return name in self.hosts or (self.any_ip and _is_ip(name))

    def token_ok(self, offered: str | None) -> bool:
        if self.token is None:
            return True
        return offered is not None and hmac.compare_digest(offered.encode(), self.token.encode())


@dataclass
class _Request:
    """The few parts of an ASGI request the checks read."""

    method: str
    path: str
    headers: dict[str, str] = field(default_factory=dict)
    query: dict[str, list[str]] = field(default_factory=dict)
    cookies: dict[str, str] = field(default_factory=dict)
    port: int | None = None  # the server's, which names the cookie

    @property
    def url_token(self) -> str | None:
        """The ``?token=`` of the URL, if any."""
        return (self.query.get("token") or [None])[0]

    @classmethod
    def of(cls, scope: Scope) -> _Request:
        headers: dict[str, str] = {}
        for k, v in scope.get("headers", ()):
            key = k.decode("latin-1").lower()
            # A repeated Host or Origin is ambiguous: keep the first, which servers route by.
            headers.setdefault(key, v.decode("latin-1"))
        cookies: dict[str, str] = {}
        if "cookie" in headers:
            jar: SimpleCookie = SimpleCookie()
            try:
                jar.load(headers["cookie"])
            except Exception:  # a malformed cookie header is no token, not an error
                jar = SimpleCookie()
            cookies = {k: m.value for k, m in jar.items()}
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        port = (scope.get("server") or (None, None))[1]
        return cls(
            scope.get("method", "GET"), scope.get("path", "/"), headers, query, cookies, port
        )


def cookie_name(port: int | None) -> str:
    # Cookies ignore the port: two editors on one machine need two names.
    return f"quadwalk_token_{port or 0}"


class GuardMiddleware:
    """ASGI middleware enforcing an :class:`AccessPolicy` (see the module docstring).

    ``json_paths`` is a predicate on the path: which ``POST`` endpoints take JSON.
    """

    def __init__(
        self, app: ASGIApp, policy: AccessPolicy, json_paths: Callable[[str], bool]
    ) -> None:
        self.app = app
        self.policy = policy
        self.json_paths = json_paths

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        req = _Request.of(scope)
        refusal = self.refusal(req, scope)
        if refusal is not None:
            status, message = refusal
            await _send_error(send, status, message)
            return
        if self.policy.token is not None and self.policy.token_ok(req.url_token):
            # The URL's token, once: keep it in a cookie so the page's own requests carry it.
            # (Only the right one: the public static files are answered whatever the token,
            # and their answer must not hand the real one to whoever guessed.)
            morsel = (
                f"{cookie_name(req.port)}={self.policy.token}; Path=/; HttpOnly; SameSite=Strict"
            )

            async def send_with_cookie(message: Message) -> None:
                if message["type"] == "http.response.start":
                    headers = list(message.get("headers", []))
                    headers.append((b"set-cookie", morsel.encode("latin-1")))
                    message["headers"] = headers
                await send(message)

            await self.app(scope, receive, send_with_cookie)
            return
        await self.app(scope, receive, send)

    def refusal(self, req: _Request, scope: Scope) -> tuple[int, str] | None:
        """(status, message) if the request is refused, else None."""
        policy = self.policy
        host = req.headers.get("host")
        if not policy.host_allowed(host):
            shown = host_name(host) if host else ""
            if not host:
                return 403, "missing Host header: the editor answers only requests naming it"
            names = ", ".join(sorted(f"[{h}]" if ":" in h else h for h in policy.hosts))
            return 403, (
                f"Host {shown!r} is not allowed: the editor answers {names}"
                f" (start it with --allow-host {shown} to add it)"
            )
        if req.method in UNSAFE_METHODS:
            origin = req.headers.get("origin")
            if origin is not None and not _same_origin(origin, host or "", scope):
                return 403, (
                    f"cross-origin request from {origin!r} refused: only the editor's own "
                    "page may change things"
                )
            site = req.headers.get("sec-fetch-site")
            if site is not None and site not in ("same-origin", "none"):
                return 403, f"cross-site request refused (Sec-Fetch-Site: {site})"
            ctype = req.headers.get("content-type", "").split(";", 1)[0].strip().lower()
            upload = UPLOAD_TYPES.get(req.path)
            if upload is not None:
                if ctype not in upload:
                    return 415, (
                        f"the body must be Content-Type: {' or '.join(upload)}, "
                        f"got {ctype or 'none'}"
                    )
            elif self.json_paths(req.path) and ctype != "application/json":
                got = ctype or "none"
                return 415, f"the body must be Content-Type: application/json, got {got}"
        if policy.token is not None and not req.path.startswith(PUBLIC_PREFIXES):
            offered = (
                req.url_token
                or req.cookies.get(cookie_name(req.port))
                or _authorization_token(req.headers.get("authorization"))
            )
            if not policy.token_ok(offered):
                return 403, (
                    "this editor needs its token: open the URL that `quadwalk edit` printed "
                    "(…/?token=…), or send 'Authorization: token …'"
                )
        return None


def _authorization_token(value: str | None) -> str | None:
    if not value:
        return None
    scheme, _, rest = value.partition(" ")
    return rest.strip() if scheme.lower() in ("token", "bearer") else None


def _same_origin(origin: str, host_header: str, scope: Scope) -> bool:
    if origin == "null":  # sandboxed frames, file:// pages, some redirects: never ours
        return False
    parts = urlsplit(origin)
    scheme = scope.get("scheme", "http")
    return parts.scheme == scheme and parts.netloc.lower() == host_header.strip().lower()


async def _send_error(send: Send, status: int, message: str) -> None:
    from quadwalk.edit.errors import error_body

    body = json.dumps(error_body(message)).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


__all__ = [
    "LOOPBACK_HOSTS",
    "UPLOAD_TYPES",
    "AccessPolicy",
    "GuardMiddleware",
    "cookie_name",
    "host_name",
    "new_token",
]
