"""Who may press the panel's buttons: tried over real HTTP on loopback, token by token."""
from __future__ import annotations

import asyncio
from typing import List

from aiohttp.test_utils import TestClient, TestServer

from headchair_panel.core.panel import ACTIONS, Access, PanelState, is_loopback
from headchair_panel.server import TOKEN_HEADER, make_app


class Backend:
    """Records presses; serves a fixed state and no image."""

    def __init__(self) -> None:
        self.pressed: List[str] = []
        self.state = PanelState()

    def state_json(self) -> dict:
        return self.state.to_json(0, False)

    def jpeg(self) -> tuple:
        return 0, None

    def press(self, action: str) -> None:
        self.pressed.append(action)


def _run(access: Access, scenario) -> Backend:
    backend = Backend()

    async def main() -> None:
        async with TestClient(TestServer(make_app(backend, access), host='127.0.0.1')) as client:
            await scenario(client)
    asyncio.run(main())
    return backend


def test_a_tablet_without_the_token_is_view_only_and_wrong_tokens_are_counted() -> None:
    """Served for a tablet: the page has no token; no, wrong or near tokens are all refused."""
    access = Access('0.0.0.0', always_ask=False)
    assert not access.loopback and access.page_token() == ''
    right = access.token
    wrong = ['', 'x', right[:-1], right + 'x', right.upper() if right.upper() != right else 'y',
             right[::-1]]
    seen = {}

    async def scenario(client) -> None:
        page = await (await client.get('/')).text()
        seen['page'] = page
        state = await client.get('/api/state')
        seen['state'] = state.status
        for action in ACTIONS:
            r = await client.post(f'/api/{action}')              # no token at all
            seen.setdefault('none', []).append(r.status)
            for token in wrong:
                r = await client.post(f'/api/{action}', headers={TOKEN_HEADER: token})
                seen.setdefault('wrong', []).append(r.status)
        body = await (await client.get('/api/state')).json()
        seen['refused'] = body['refused_tokens']
        for action in ACTIONS:
            r = await client.post(f'/api/{action}', headers={TOKEN_HEADER: right})
            seen.setdefault('right', []).append(r.status)
        seen['unknown'] = (await client.post('/api/drive', headers={TOKEN_HEADER: right})).status

    backend = _run(access, scenario)
    assert 'const PAGE_TOKEN = "";' in seen['page'] and right not in seen['page']
    assert seen['state'] == 200                                  # view-only: it still sees
    assert set(seen['none']) == {403} and set(seen['wrong']) == {403}
    assert seen['refused'] == len(ACTIONS) * (1 + len(wrong)) == access.refused
    assert seen['right'] == [200] * len(ACTIONS) and seen['unknown'] == 404
    assert backend.pressed == list(ACTIONS)                      # only the right token pressed


def test_the_chairs_own_computer_gets_a_page_with_the_token() -> None:
    """Loopback: the page carries the token; a page served under another host name is refused."""
    access = Access('127.0.0.1')
    seen = {}

    async def scenario(client) -> None:
        seen['page'] = await (await client.get('/')).text()
        seen['estop'] = (await client.post('/api/estop',
                                           headers={TOKEN_HEADER: access.token})).status
        seen['rebound'] = (await client.post('/api/enable', headers={
            TOKEN_HEADER: access.token, 'Host': 'attacker.example:8080'})).status
        seen['rebound_page'] = (await client.get('/', headers={'Host': 'attacker.example'})).status

    backend = _run(access, scenario)
    assert f'const PAGE_TOKEN = "{access.token}";' in seen['page']
    assert seen['estop'] == 200 and backend.pressed == ['estop']
    assert seen['rebound'] == 421 and seen['rebound_page'] == 421
    assert is_loopback('localhost') and is_loopback('::1') and not is_loopback('198.51.100.1')


def test_always_asking_on_loopback_keeps_the_token_off_the_page() -> None:
    """require_token_in_url: even the local page needs #token= (a shared kiosk computer)."""
    access = Access('127.0.0.1', token='fixed-token-for-the-test', always_ask=True)
    seen = {}

    async def scenario(client) -> None:
        seen['page'] = await (await client.get('/')).text()
        seen['enable'] = (await client.post('/api/enable')).status

    _run(access, scenario)
    assert 'fixed-token-for-the-test' not in seen['page'] and seen['enable'] == 403
