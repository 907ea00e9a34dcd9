"""The panel's web server (aiohttp): one page, its state, the debug image and the buttons.

Nothing here waits on ROS: the state and the latest JPEG are read as the ROS thread last left
them, and a button press is handed over at once (the E-STOP is published from this very
request), so a slow image or a busy gate never delays a stop.
"""
from __future__ import annotations

import json
import pathlib
from typing import Callable, Optional, Protocol

from aiohttp import web

from headchair_panel.core.panel import ACTIONS, Access

__all__ = ['Backend', 'make_app']

TOKEN_HEADER = 'X-Headchair-Token'


class Backend(Protocol):
    """What the server needs from the ROS side."""

    def state_json(self) -> dict:
        """The page's state."""

    def jpeg(self) -> tuple:
        """(frame number, JPEG bytes or None)."""

    def press(self, action: str) -> None:
        """Press one of ACTIONS."""


def _page(access: Access) -> str:
    html = (pathlib.Path(__file__).parent / 'static' / 'index.html').read_text(encoding='utf-8')
    return html.replace('"__PAGE_TOKEN__"', json.dumps(access.page_token()))


def make_app(backend: Backend, access: Access,
             log: Optional[Callable[[str], None]] = None) -> web.Application:
    """The aiohttp application of the panel."""
    page = _page(access)
    say = log or (lambda _m: None)

    @web.middleware
    async def loopback_host(request: web.Request, handler):
        if not access.host_ok(request.headers.get('Host', '')):
            return web.json_response({'error': 'wrong Host for a loopback panel'}, status=421)
        return await handler(request)

    async def index(_request: web.Request) -> web.Response:
        return web.Response(text=page, content_type='text/html',
                            headers={'Cache-Control': 'no-store'})

    async def state(_request: web.Request) -> web.Response:
        body = backend.state_json()
        body['refused_tokens'] = access.refused
        return web.json_response(body, headers={'Cache-Control': 'no-store'})

    async def image(_request: web.Request) -> web.Response:
        frame, data = backend.jpeg()
        if data is None:
            return web.Response(status=204, headers={'X-Frame': str(frame)})
        return web.Response(body=data, content_type='image/jpeg',
                            headers={'X-Frame': str(frame), 'Cache-Control': 'no-store'})

    async def command(request: web.Request) -> web.Response:
        action = request.match_info['action']
        if action not in ACTIONS:
            raise web.HTTPNotFound()
        if not access.check(request.headers.get(TOKEN_HEADER)):
            say(f'refused {action}: wrong or missing token from {request.remote} '
                f'({access.refused} refused so far)')
            return web.json_response({'ok': False, 'error': 'wrong or missing token: view only',
                                      'refused_tokens': access.refused}, status=403)
        backend.press(action)
        return web.json_response({'ok': True, 'action': action})

    app = web.Application(middlewares=[loopback_host])
    app.router.add_get('/', index)
    app.router.add_get('/api/state', state)
    app.router.add_get('/api/image.jpg', image)
    app.router.add_post('/api/{action}', command)
    return app
