"""``rotorbal main``: the main job run by ``./build.sh run``."""

from __future__ import annotations

from types import SimpleNamespace

from . import modal


def register(sub) -> None:
    p = sub.add_parser("main", help="the main job (what ./build.sh run does)")
    p.set_defaults(func=run)


def run(args) -> int:
    return modal.run(SimpleNamespace(model="deepthikumar2013", speed=0.0, count=8, json=False))
