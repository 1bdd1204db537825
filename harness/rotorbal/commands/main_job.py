"""``rotorbal main``: the main job run by ``./build.sh run``: the balancing demo.

Runs ``rotorbal balance`` with no model (deepthikumar2013 with the planted unbalance and bow
of :data:`rotorbal.workflow.DEMO_PLANTED`) and writes the report to ``out/balance``.
"""

from __future__ import annotations

from . import balance


def register(sub) -> None:
    p = sub.add_parser("main", help="the main job (what ./build.sh run does): the balancing "
                                    "demo, report in out/balance")
    balance.add_options(p)
    p.set_defaults(func=run, model=None)


def run(args) -> int:
    return balance.run(args)
