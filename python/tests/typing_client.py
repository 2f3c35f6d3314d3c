"""Type-checked, never run: a user's code against the installed package.

python/ci.sh runs ``mypy --strict`` on this file from outside the source tree, so ``uuvlmi``
resolves to the installed package: without its ``py.typed`` marker mypy would reject the import
(``missing library stubs or py.typed marker``). The ``type: ignore[...]`` lines must be errors
(``--strict`` includes ``--warn-unused-ignores``): they pin down that the signatures are
precise enough to catch a misspelt keyword or a wrong argument type.
"""

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import uuvlmi

PATH3 = [[0, 1, 0], [1, 0, 1], [0, 1, 0]]


def client() -> None:
    version: str = uuvlmi.__version__
    m: dict[str, Any] = uuvlmi.margin(PATH3, [1, 0, 0], kp=1.5, kv=3, methods="exact", r=0.1, rho1=6.0)
    exact: float | None = m["max_tau"]["exact"]
    d = uuvlmi.design(np.array(PATH3), np.ones(3), 0.1, criterion="theorem2", kp_range=(0.5, 5), grid=4, objective="delay")
    uuvlmi.check(PATH3, [1, 0, 0], d["gains"], "theorem2", tau=0.1)
    uuvlmi.check(PATH3, [1, 0, 0], Path("examples/gains/paper-example2.json"), "theorem2", tau=0.1)
    uuvlmi.delay_margin(0, -1, order=1, mu="unknown", falsify=True)
    uuvlmi.switching_design([(PATH3, [1, 0, 0]), (PATH3, [1, 0, 1])], 0.2, grid=4)
    run = uuvlmi.simulate(Path("examples/paper-example2.json"), out="out", figures=False)
    t: np.ndarray[Any, Any] = run["trajectory"]["t"]
    mc = uuvlmi.simulate("examples/scenarios/real-vehicle/near-formation.json", out=Path("mc"), monte_carlo=100, seed=1)
    worst: float = mc["ultimate_position_error"]["worst_m"]
    uuvlmi.sdp("problem.dat-s", gap_tol=1e-8)
    with ThreadPoolExecutor(2) as pool:
        summary = uuvlmi.campaign("examples/campaigns/quick.json", out=Path("out"), client=pool, batch_size=4)
    ran: int = summary["ran"]
    uuvlmi.campaign({"job": "margin", "fixed": {"kp": 1.5, "kv": 3}}, "out", jobs=2)
    print(version, exact, t, worst, ran)

    uuvlmi.design(PATH3, [1, 0, 0], 0.1, gird=4)  # type: ignore[call-arg]
    uuvlmi.design(PATH3, [1, 0, 0], 0.1, objective="fast")  # type: ignore[arg-type]
    uuvlmi.design(PATH3, [1, 0, 0], 0.1, "theorem2")  # type: ignore[call-arg]
    uuvlmi.margin(PATH3, [1, 0, 0], 1.5, 3, kd=2)  # type: ignore[call-arg]
    uuvlmi.switching_design([(PATH3, [1, 0, 0])], 0.2, objective="delay")  # type: ignore[call-arg]
    uuvlmi.check(PATH3, [1, 0, 0], {"kp": 1.5, "kv": 3}, "theorem1", tau="0.1")  # type: ignore[arg-type]
    uuvlmi.simulate("s.json", monte_carlo="100")  # type: ignore[arg-type]
    uuvlmi.campaign("c.json", "out", jobs="2")  # type: ignore[arg-type]
    uuvlmi.campaign("c.json", "out", None, 2)  # type: ignore[call-arg]
    uuvlmi.campaign("c.json", "out", retry=2)  # type: ignore[call-arg]
    uuvlmi.simulate("s.json", None, True, False, 100)  # type: ignore[call-arg]
